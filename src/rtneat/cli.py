"""The `rtneat` command: parse, validate, delegate. No algorithm lives here."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

# Ctrl-C while the program starts (these imports, typer building the commands: a second or so)
# exits 130 quietly, not with a traceback; each command puts the default handler back first.
# Only as the `rtneat` program: a process that merely imports this module keeps its handler.
_program = Path(sys.argv[0]) if sys.argv and sys.argv[0] else Path()
PROGRAM = "rtneat" in (_program.name, _program.parent.name)
if PROGRAM:
    signal.signal(signal.SIGINT, lambda signum, frame: sys.exit(130))

import functools
import importlib
import json
import os
import threading
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated, NoReturn, Optional, ParamSpec

import typer
from rich.markup import escape

from rtneat.errors import RtneatError
from rtneat.experiments.progress import Bar, ProgressReporter, console

P = ParamSpec("P")

if TYPE_CHECKING:
    from rtneat.config import Config
    from rtneat.tasks.game import EvolvingGame, GameSummary

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Real-time NEAT (rtNEAT) neuroevolution: run, resume, inspect and compare experiments.",
)
MAX_DRAWN_GENES = 2_000  # a drawing takes seconds up to here; beyond, no one can read it anyway

SetOption = Annotated[
    Optional[list[str]],  # noqa: UP045 - typer needs Optional here
    typer.Option("--set", help="Override a config value: section.key=value (repeatable)."),
]


def note(message: str) -> None:
    """A line for the user on stderr, never wrapped or styled."""
    console.print(escape(message), highlight=False, soft_wrap=True)


def prepare(config: Config) -> None:
    """Compile the core for this kind of run, or load it from the cache; when it compiles, one
    line says so, and another how long it took (`experiments.compiling`)."""
    from rtneat.experiments.compiling import prepare as prepare_kind

    prepare_kind(config, note)


def import_in_background(module: str) -> None:
    """Import `module` on a daemon thread while the run goes on: the compiled core releases
    the GIL, so a slow import (matplotlib, for the run's plot) overlaps the evolution instead
    of following it. A failing import is left for the main thread to meet and report."""

    def load() -> None:
        try:
            importlib.import_module(module)
        except Exception:  # noqa: S110 - imported again where it is used, and reported there
            pass

    threading.Thread(target=load, name=f"import {module}", daemon=True).start()


def fail(message: str, code: int = 2) -> NoReturn:
    console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def environment_errors(command: Callable[P, None]) -> Callable[P, None]:
    """Every failure is one line and exit 2: the input's (RtneatError) and the machine's (a
    full disk, a read-only or vanished directory, an over-long name, no memory, input nested
    too deep); a Ctrl-C no handler below caught is one line and exit 130."""

    @functools.wraps(command)
    def guarded(*args: P.args, **kwargs: P.kwargs) -> None:
        if threading.current_thread() is threading.main_thread():  # start-up is over (the top)
            signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            with warnings.catch_warnings():
                warnings.showwarning = _show_warning
                command(*args, **kwargs)
        except RtneatError as exc:
            fail(str(exc))
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            notes = "".join(f"; {n}" for n in getattr(exc, "__notes__", ()))
            fail(f"{where}{exc.strerror or exc}{notes}")
        except MemoryError:
            fail("out of memory (use a smaller population.size or --agents)")
        except RecursionError:
            fail("input nested too deeply to read")
        except KeyboardInterrupt:  # before a command's own handler is in place (start-up)
            note("interrupted")
            if PROGRAM:  # an interrupt inside an import can still end the process by SIGINT
                sys.stdout.flush()  # at exit (seen as status -2 by the fuzz suite): end now
                sys.stderr.flush()
                os._exit(130)
            raise typer.Exit(130) from None

    return guarded


def _show_warning(message: Warning | str, category: type[Warning], *args: object,
                  **kwargs: object) -> None:  # fmt: skip
    """A warning of rtneat's (a config that may not run as meant) as one line, as errors are."""
    from rtneat.errors import ConfigWarning

    if issubclass(category, ConfigWarning):
        note(f"warning: {message}")
    else:
        _default_show_warning(message, category, *args, **kwargs)  # type: ignore[arg-type]


_default_show_warning = warnings.showwarning


def check_seed(seed: int, option: str = "--seed") -> None:
    from rtneat.config import MAX_COUNT

    if not 0 <= seed <= MAX_COUNT:
        fail(f"{option}: {seed} must be an integer in [0, 2**62]")


def _summary_line(summary, out_dir: Path) -> str:
    state = "solved" if summary.solved else "not solved"
    return (
        f"{summary.experiment} seed {summary.seed}: {state} after {summary.reproductions} "
        f"reproductions, best fitness {summary.best_fitness:.4f}, {summary.wall_s:.1f} s "
        f"-> {out_dir}/fitness.png"
    )


@app.command("list")
@environment_errors
def list_experiments() -> None:
    """List the shipped experiments, one line each."""
    from rtneat.experiments.registry import descriptions

    items = descriptions()
    width = max(map(len, items))
    for name, description in items.items():
        typer.echo(f"{name:<{width}}  {description}")


@app.command("compile")
@environment_errors
def compile_core(
    kinds: Annotated[
        Optional[list[str]],  # noqa: UP045 - typer needs Optional here
        typer.Argument(
            help="Kinds of run: truth-table, generational, recurrent, schedules, eda, python, "
            "vector-agents, gymnasium, gymnasium-realtime, game (all by default).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Compile the core ahead of time, so that runs of these kinds start at once."""
    from rtneat.experiments.compiling import compile_kinds

    compile_kinds(kinds or None, note)


@app.command()
@environment_errors
def run(
    experiment: Annotated[str, typer.Argument(help="A shipped experiment name or a TOML file.")],
    seed: Annotated[int, typer.Option(help="Seed of every random choice in the run.")] = 1,
    out_dir: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--out", help="Output directory [default: runs/NAME-seedN]."),
    ] = None,
    set_: SetOption = None,
    overwrite: Annotated[
        bool, typer.Option(help="Replace the files of an earlier run in the output directory.")
    ] = False,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
    workers: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option(
            help="Gymnasium steady: worker processes that play the episodes "
            "(evaluation.workers; also evaluation.batch unless it is set)."
        ),
    ] = None,
    scheduler: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(
            help="Gymnasium steady: a Dask scheduler, tcp://HOST:PORT, whose workers "
            "play the episodes (evaluation.scheduler)."
        ),
    ] = None,
) -> None:
    """Run an experiment to its budget or stop fitness and write its results."""
    from rtneat.experiments.problems import check_task
    from rtneat.experiments.registry import load_experiment
    from rtneat.experiments.runner import RUN_FILES, EarlierRunKept, run_experiment
    from rtneat.io.rundir import check_output_dir
    from rtneat.tasks.python import FitnessInterrupted

    check_seed(seed)
    overrides = list(set_ or [])
    if workers is not None:
        overrides.append(f"evaluation.workers={workers}")
    if scheduler is not None:
        overrides.append(f"evaluation.scheduler={json.dumps(scheduler)}")
    config = load_experiment(experiment, overrides)
    if config.task.type == "game":
        fail(f"{experiment} is a real-time game experiment; run it with `rtneat game {experiment}`")
    check_task(config)
    target = out_dir or Path("runs") / f"{config.experiment.name}-seed{seed}"
    check_output_dir(target, "--out")
    existing = [f for f in RUN_FILES if (target / f).exists()]
    if existing and not overwrite:
        fail(
            f"{target} already holds a run ({', '.join(existing)}); "
            f"continue it with `rtneat resume {target}`, or pass --overwrite or another --out"
        )
    import_in_background("rtneat.analysis.plots")  # for the plot at the end
    prepare(config)
    try:
        result = run_experiment(
            config,
            seed,
            target,
            ProgressReporter(f"{config.experiment.name} seed {seed}", quiet),
            overwrite=overwrite,
        )
    except EarlierRunKept:
        note(f"interrupted before the new run's first checkpoint: {target} keeps the earlier run")
        raise typer.Exit(130) from None
    except FitnessInterrupted:
        note(
            f"interrupted inside the fitness function: {target} keeps its last checkpoint; "
            f"continue: rtneat resume {target}"
        )
        raise typer.Exit(130) from None
    except KeyboardInterrupt:
        note(f"interrupted: what was done is saved in {target}; continue: rtneat resume {target}")
        raise typer.Exit(130) from None
    typer.echo(_summary_line(result.summary(), target))


@app.command()
@environment_errors
def resume(
    run_dir: Annotated[Path, typer.Argument(help="A run directory holding checkpoint.json.")],
    reproductions: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option(help="New total budget of reproductions [default: the config's]."),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
) -> None:
    """Continue a run from its checkpoint, exactly as if it had never stopped."""
    from rtneat.config import MAX_COUNT, check_min_lifetime
    from rtneat.experiments.runner import load_run
    from rtneat.io.rundir import locked

    if reproductions is not None and not 0 <= reproductions <= MAX_COUNT:
        fail(f"--reproductions: {reproductions} must be an integer in [0, 2**62]")
    if not (run_dir / "checkpoint.json").is_file():
        fail(f"{run_dir / 'checkpoint.json'}: no checkpoint to resume (is {run_dir} a run?)")
    with locked(run_dir):
        run_ = load_run(run_dir / "checkpoint.json")
        budget = run_.config.run.reproductions if reproductions is None else reproductions
        if budget < run_.reproductions:
            fail(f"--reproductions: {budget} is below the {run_.reproductions} already done")
        check_min_lifetime(run_.config, budget)
        import_in_background("rtneat.analysis.plots")
        prepare(run_.config)
        label = f"{run_.config.experiment.name} seed {run_.seed}"
        try:
            run_.advance(
                budget, ProgressReporter(label, quiet), on_checkpoint=run_.write_checkpoint
            )
        except KeyboardInterrupt:
            run_.save_interrupted()
            kept = (
                "saved"
                if run_.consistent
                else "inside the fitness function; kept the last checkpoint"
            )
            note(f"interrupted: {kept} in {run_dir}; continue: rtneat resume {run_dir}")
            raise typer.Exit(130) from None
        summary = run_.write_outputs()
    typer.echo(_summary_line(summary, run_dir))


@app.command("eval", context_settings={"ignore_unknown_options": True})  # -0.7 is a value
@environment_errors
def eval_genome(
    genome_file: Annotated[Path, typer.Argument(help="A genome JSON file (best.json).")],
    inputs: Annotated[list[float], typer.Argument(help="One value per input node.")],
) -> None:
    """Print the network's outputs for one input row, at full precision."""
    import numpy as np

    from rtneat.io.jsonio import load_genome
    from rtneat.network.network import Network

    try:
        genome = load_genome(genome_file)
    except RtneatError as exc:
        fail(str(exc))
    expected = len(genome.input_ids)
    if len(inputs) != expected:
        fail(f"{genome_file} has {expected} inputs, but {len(inputs)} values were given")
    outputs = Network.from_genome(genome).activate(np.array([inputs], dtype=np.float64))[0]
    typer.echo(" ".join(repr(float(v)) for v in outputs))


@app.command()
@environment_errors
def show(
    genome_file: Annotated[Path, typer.Argument(help="A genome JSON file (best.json).")],
    out_file: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--out", help="PNG to write [default: next to the genome, .png]."),
    ] = None,
) -> None:
    """Draw a genome's network to a PNG."""
    from rtneat.analysis.plots import draw_network
    from rtneat.io.jsonio import atomic_path, load_genome
    from rtneat.io.rundir import check_output_file

    target = out_file or genome_file.with_suffix(".png")
    check_output_file(target, "--out", ".png")
    genome = load_genome(genome_file)
    genes = len(genome.nodes) + len(genome.connections)
    if genes > MAX_DRAWN_GENES:
        fail(
            f"{genome_file}: {len(genome.nodes)} nodes and {len(genome.connections)} connections; "
            f"show draws genomes of at most {MAX_DRAWN_GENES} nodes and connections together"
        )
    with atomic_path(target) as png:
        draw_network(genome, png, title=genome_file.name)
    typer.echo(str(target))


@app.command()
@environment_errors
def play(
    genome_file: Annotated[Path, typer.Argument(help="A genome JSON file (best.json).")],
    env: Annotated[str, typer.Option("--env", help="A Gymnasium env id, e.g. LunarLander-v3.")],
    gif: Annotated[Path, typer.Option("--gif", help="The GIF to write.")],
    seed: Annotated[int, typer.Option(help="The episode's reset seed.")] = 0,
    every: Annotated[int, typer.Option(help="Keep every N-th frame.", min=1)] = 2,
) -> None:
    """Render a genome playing one episode of a Gymnasium env to a GIF."""
    from rtneat.io.jsonio import load_genome
    from rtneat.io.rundir import check_output_file
    from rtneat.tasks.gym_replay import play_to_gif

    check_seed(seed)
    check_output_file(gif, "--gif", ".gif")
    genome = load_genome(genome_file)
    done = play_to_gif(genome, env, gif, seed=seed, every=every)
    typer.echo(
        f"{gif}: return {done.episode_return:.1f} in {done.steps} steps ({done.frames} frames)"
    )


class SweepProgressBar(Bar):
    """Progress over a sweep's runs: done / total, and how many solved."""

    def __init__(self, quiet: bool) -> None:
        super().__init__()
        self.quiet = quiet
        self.solved = 0

    def start(self, total: int, done: int, solved: int) -> None:
        self.solved = solved
        if not self.quiet:
            status = "runs, {task.fields[solved]} solved"
            self._open("sweep", total, done, status, solved=solved)

    def advance(self, solved: bool) -> None:
        self.solved += solved
        self._set(advance=1, solved=self.solved)


@app.command()
@environment_errors
def sweep(
    experiments: Annotated[
        list[str], typer.Argument(help="Shipped experiment names or TOML files.")
    ],
    seeds: Annotated[int, typer.Option(min=1, help="Seeds per experiment.")],
    out_dir: Annotated[Path, typer.Option("--out", help="Directory of results.sqlite.")],
    first_seed: Annotated[int, typer.Option(min=0, help="The first seed.")] = 1,
    workers: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option(min=1, help="Local worker processes [default: one per core]."),
    ] = None,
    scheduler: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(help="Run on the Dask cluster of this scheduler (tcp://HOST:PORT)."),
    ] = None,
    set_: SetOption = None,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
) -> None:
    """Run every experiment over many seeds in parallel; rerun the same command to continue."""
    from rtneat.io.rundir import check_output_dir
    from rtneat.sweeps.sweep import Backend, LocalPool, plan_sweep, run_sweep

    try:
        tasks = plan_sweep(experiments, seeds, first_seed, set_ or [])
        check_output_dir(out_dir, "--out")
        if scheduler is not None and workers is not None:
            fail("--workers sets the local pool; a Dask cluster has the workers started on it")
        backend: Backend
        if scheduler is not None:
            from rtneat.sweeps.cluster import DaskCluster

            backend = DaskCluster(scheduler)
        else:
            backend = LocalPool(workers)
            # Compiled once here, each kind of run: the workers then load it from the cache.
            from rtneat.config import config_from_dict

            kinds: dict[tuple[str, str, str], Config] = {}
            for task in tasks:
                config = config_from_dict(task.config)
                kinds.setdefault(
                    (config.task.type, config.network.mode, config.schedule.kind), config
                )
            for config in kinds.values():
                prepare(config)
        outcome = run_sweep(tasks, out_dir, backend, SweepProgressBar(quiet))
    except KeyboardInterrupt:
        note(
            f"interrupted: finished runs are recorded in {out_dir}; "
            "run the same command again to continue"
        )
        raise typer.Exit(130) from None
    except RtneatError as exc:
        fail(str(exc))
    typer.echo(outcome.line())


@app.command()
@environment_errors
def report(
    results_dir: Annotated[Path, typer.Argument(help="A sweep's --out directory.")],
    baseline: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(help="Experiment to test the others against [default: xor3, or first]."),
    ] = None,
) -> None:
    """Write report.md and plots from a sweep's results: success, medians, rank tests."""
    from rtneat.analysis.report import write_report

    try:
        path = write_report(results_dir, baseline)
    except RtneatError as exc:
        fail(str(exc))
    typer.echo(str(path))


class GameProgress(Bar):
    """Progress over simulation ticks, with the share of agents inside."""

    def __init__(self, label: str) -> None:
        super().__init__()
        self.label = label

    def start(self, total: int) -> None:
        self._open(self.label, total, 0, "inside {task.fields[inside]:.0%}", inside=0.0)

    def update(self, tick: int, fraction_inside: float) -> None:
        self._set(completed=tick, inside=fraction_inside)


def _game_summary_line(summary: GameSummary, target: Path) -> str:
    reached = (
        f"≥90% inside first at tick {summary.first_tick_90}"
        if summary.first_tick_90 is not None
        else "never ≥90% inside"
    )
    return (
        f"{summary.experiment} seed {summary.seed}, {summary.agents} agents: {summary.ticks} ticks "
        f"({summary.simulated_s:.0f} s simulated), {summary.reproductions} reproductions, "
        f"{summary.fraction_inside:.0%} inside, {reached}, {summary.ticks_per_s or 0:.0f} ticks/s "
        f"-> {target}"
    )


def _check_game_options(
    headless: bool, ticks: int | None, screenshot: Path | None, gif: Path | None, gif_every: int
) -> None:
    """Option combinations that cannot work, refused before any work starts."""
    if ticks is not None and ticks < 0:
        fail(f"--ticks: {ticks} must be ≥ 0")
    if gif_every < 1:
        fail(f"--gif-every: {gif_every} must be ≥ 1")
    if headless and ticks is None:
        fail("--headless needs --ticks T (a run without a window must know when to stop)")
    if screenshot is not None and (headless or ticks is None):
        fail("--screenshot needs the window and --ticks T (headless runs write final.png in --out)")
    if gif is not None and not headless:
        fail("--gif records headless runs; add --headless --ticks T")


@app.command()
@environment_errors
def game(
    experiment: Annotated[
        str, typer.Argument(help="A shipped game experiment name or a TOML file.")
    ] = "game-circle-100",
    agents: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option(help="Number of agents [default: the config's population.size]."),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of every random choice in the run.")] = 1,
    set_: SetOption = None,
    headless: Annotated[bool, typer.Option(help="Run without a window (needs --ticks).")] = False,
    ticks: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option(help="Simulation ticks to run (60 a simulated second), then stop."),
    ] = None,
    out_dir: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--out", help="Headless output directory [default: runs/NAME-seedN]."),
    ] = None,
    gif: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option(help="Headless: record an animated GIF to this file."),
    ] = None,
    gif_every: Annotated[int, typer.Option(help="Keep every K-th tick in the GIF.")] = 6,
    screenshot: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option(help="Window: save the last frame after --ticks T ticks, then exit."),
    ] = None,
) -> None:
    """Evolve agents in the real-time game: in a window, or headless with metrics and a frame."""
    from rtneat.config import MAX_COUNT, check_memory
    from rtneat.experiments.registry import load_experiment
    from rtneat.io.rundir import check_output_dir, check_output_file
    from rtneat.tasks.game import EvolvingGame, require_game

    _check_game_options(headless, ticks, screenshot, gif, gif_every)
    check_seed(seed)
    if not headless:
        _require_viewer()
    if agents is not None and not 2 <= agents <= MAX_COUNT:
        fail(f"--agents: {agents}; rtNEAT needs at least 2 agents")
    if ticks is not None and ticks > MAX_COUNT:
        fail(f"--ticks: {ticks} must be at most 2**62")
    if gif is not None:
        check_output_file(gif, "--gif", ".gif")
    if screenshot is not None:
        check_output_file(screenshot, "--screenshot", ".png")
    config = load_experiment(experiment, set_ or [])
    require_game(config)
    if agents is not None:
        check_memory(config, agents, "--agents")
    if gif is not None:
        _check_gif_memory(config, ticks or 0, gif_every)
    if headless:
        check_output_dir(out_dir or Path("runs") / f"{config.experiment.name}-seed{seed}", "--out")
    prepare(config)
    if not headless:
        session = EvolvingGame(config, seed=seed, num_agents=agents)
    if headless:
        _run_game_headless(config, seed, agents, ticks or 0, out_dir, gif, gif_every)
    else:
        _run_game_window(session, ticks, screenshot)


def _check_gif_memory(config: Config, ticks: int, every: int) -> None:
    """The GIF's frames are held in memory until the end (one byte a pixel): refuse too many."""
    from rtneat.config import available_memory
    from rtneat.game.render import MAX_GIF_FRAMES

    frames = min(MAX_GIF_FRAMES, -(-ticks // every))
    need = frames * round(config.game.width) * round(config.game.height)
    have = available_memory()
    if have is not None and need > have:
        fail(
            f"--gif: {frames} frames of {config.game.width:g}×{config.game.height:g} px need "
            f"about {need / 2**30:.1f} GiB, more than the {have / 2**30:.1f} GiB available "
            "(raise --gif-every or lower --ticks)"
        )


def _run_game_headless(
    config: Config,
    seed: int,
    agents: int | None,
    ticks: int,
    out_dir: Path | None,
    gif: Path | None,
    gif_every: int,
) -> None:
    from rtneat.game.render import GifRecorder
    from rtneat.io.rundir import locked
    from rtneat.tasks.game import min_lifetime_ticks, run_headless

    target = out_dir or Path("runs") / f"{config.experiment.name}-seed{seed}"
    if min_lifetime_ticks(config) > ticks:
        note(
            f"note: population.min_lifetime {config.population.min_lifetime} s is "
            f"{min_lifetime_ticks(config)} ticks, more than --ticks {ticks}: no agent will be "
            "replaced in this run"
        )
    recorder = GifRecorder(gif, every=gif_every) if gif is not None else None
    try:
        # One writer; temp files a killed game left are removed; a game that fails leaves no
        # directory it created (and only one it created and holds the lock of).
        with locked(target, discard_on_failure=True):
            run_ = run_headless(
                config,
                seed=seed,
                ticks=ticks,
                out_dir=target,
                num_agents=agents,
                reporter=GameProgress(f"{config.experiment.name} seed {seed}"),
                gif=recorder,
            )
    except KeyboardInterrupt:
        saved = f" and {gif}" if recorder is not None and recorder.frames else ""
        note(f"interrupted: metrics, summary and the final frame are written to {target}{saved}")
        raise typer.Exit(130) from None
    typer.echo(_game_summary_line(run_.summary(), target))


def _require_viewer() -> None:
    """Arcade is the `viewer` extra: without it the window is refused before any work starts."""
    try:
        import rtneat.game.viewer  # noqa: F401
    except ImportError as exc:
        missing = (exc.name or "").partition(".")[0]
        detail = "" if missing == "arcade" else f" ({exc})"
        fail(
            f"the game window needs Arcade{detail}: pip install 'rtneat[viewer]' "
            "(or use --headless --ticks T)"
        )


def _run_game_window(session: EvolvingGame, ticks: int | None, screenshot: Path | None) -> None:
    from rtneat.game.viewer import run_viewer

    try:
        saved = run_viewer(session, ticks=ticks, screenshot=screenshot)
    except Exception as exc:  # pyglet's NoSuchDisplayException and friends: no screen here
        if "display" not in f"{type(exc).__name__} {exc}".lower():
            raise
        fail(f"no display to open a window on ({exc}); run under xvfb-run or use --headless")
    stats = session.stats()
    shot = f" -> {saved}" if saved is not None else ""
    typer.echo(
        f"{session.config.experiment.name} seed {session.seed}: {stats.tick} ticks, "
        f"{stats.reproductions} reproductions, {stats.fraction_inside:.0%} inside{shot}"
    )


def main() -> None:  # pragma: no cover - console script entry for `python -m rtneat`
    app(prog_name="rtneat")


if __name__ == "__main__":  # pragma: no cover
    main()
