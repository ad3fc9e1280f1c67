"""The `rtneat` command: parse, validate, delegate. No algorithm lives here."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from rtneat.errors import RtneatError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Real-time NEAT (rtNEAT) neuroevolution: run, resume, inspect and compare experiments.",
)
console = Console(stderr=True)

SetOption = Annotated[
    Optional[list[str]],  # noqa: UP045 - typer needs Optional here
    typer.Option("--set", help="Override a config value: section.key=value (repeatable)."),
]


def fail(message: str, code: int = 2) -> None:
    console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


class ProgressReporter:
    """A rich progress bar over reproductions, with the best fitness so far."""

    def __init__(self, label: str, quiet: bool) -> None:
        self.label = label
        self.quiet = quiet
        self.progress: Progress | None = None
        self.task = None

    def start(self, total: int, done: int) -> None:
        if self.quiet:
            return
        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("best {task.fields[best]:.4f}"),
            TimeElapsedColumn(),
            console=console,
            transient=True,
        )
        self.progress.start()
        self.task = self.progress.add_task(self.label, total=total, completed=done, best=0.0)

    def update(self, done: int, best_fitness: float) -> None:
        if self.progress is not None:
            self.progress.update(self.task, completed=done, best=best_fitness)

    def finish(self) -> None:
        if self.progress is not None:
            self.progress.stop()
            self.progress = None


def _summary_line(summary, out_dir: Path) -> str:
    state = "solved" if summary.solved else "not solved"
    return (
        f"{summary.experiment} seed {summary.seed}: {state} after {summary.reproductions} "
        f"reproductions, best fitness {summary.best_fitness:.4f}, {summary.wall_s:.1f} s "
        f"-> {out_dir}/fitness.png"
    )


@app.command("list")
def list_experiments() -> None:
    """List the shipped experiments, one line each."""
    from rtneat.experiments.registry import descriptions

    items = descriptions()
    width = max(map(len, items))
    for name, description in items.items():
        typer.echo(f"{name:<{width}}  {description}")


@app.command()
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
) -> None:
    """Run an experiment to its budget or stop fitness and write its results."""
    from rtneat.experiments.registry import load_experiment
    from rtneat.experiments.runner import RUN_FILES, run_experiment

    try:
        config = load_experiment(experiment, set_ or [])
    except RtneatError as exc:
        fail(str(exc))
    target = out_dir or Path("runs") / f"{config.experiment.name}-seed{seed}"
    existing = [f for f in RUN_FILES if (target / f).exists()]
    if existing and not overwrite:
        fail(
            f"{target} already holds a run ({', '.join(existing)}); "
            f"continue it with `rtneat resume {target}`, or pass --overwrite or another --out"
        )
    created = not target.exists()
    try:
        result = run_experiment(
            config, seed, target, ProgressReporter(f"{config.experiment.name} seed {seed}", quiet)
        )
    except KeyboardInterrupt:
        console.print(
            f"interrupted: what was done is saved in {target}; continue with `rtneat resume {target}`"
        )
        raise typer.Exit(130) from None
    except RtneatError as exc:
        if created:
            shutil.rmtree(target, ignore_errors=True)
        fail(str(exc))
    typer.echo(_summary_line(result.summary(), target))


@app.command()
def resume(
    run_dir: Annotated[Path, typer.Argument(help="A run directory holding checkpoint.json.")],
    reproductions: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option(help="New total budget of reproductions [default: the config's]."),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
) -> None:
    """Continue a run from its checkpoint, exactly as if it had never stopped."""
    from rtneat.experiments.runner import Run

    try:
        run_ = Run.from_checkpoint(run_dir / "checkpoint.json")
    except RtneatError as exc:
        fail(str(exc))
    budget = run_.config.run.reproductions if reproductions is None else reproductions
    if budget < run_.loop.reproductions:
        fail(f"--reproductions: {budget} is below the {run_.loop.reproductions} already done")
    label = f"{run_.config.experiment.name} seed {run_.seed}"
    try:
        run_.advance(budget, ProgressReporter(label, quiet), on_checkpoint=run_.write_checkpoint)
    except KeyboardInterrupt:
        run_.write_outputs()
        console.print(f"interrupted: saved in {run_dir}; continue with `rtneat resume {run_dir}`")
        raise typer.Exit(130) from None
    except RtneatError as exc:
        fail(str(exc))
    summary = run_.write_outputs()
    typer.echo(_summary_line(summary, run_dir))


@app.command("eval")
def eval_genome(
    genome_file: Annotated[Path, typer.Argument(help="A genome JSON file (best.json).")],
    inputs: Annotated[list[float], typer.Argument(help="One value per input node.")],
) -> None:
    """Print the network's outputs for one input row, at full precision."""
    import numpy as np

    from rtneat.io.jsonio import load_genome
    from rtneat.network.phenotype import compile_genome

    try:
        genome = load_genome(genome_file)
    except RtneatError as exc:
        fail(str(exc))
    expected = len(genome.input_ids)
    if len(inputs) != expected:
        fail(f"{genome_file} has {expected} inputs, but {len(inputs)} values were given")
    outputs = compile_genome(genome).evaluate(np.array([inputs], dtype=np.float64))[0]
    typer.echo(" ".join(repr(float(v)) for v in outputs))


@app.command()
def show(
    genome_file: Annotated[Path, typer.Argument(help="A genome JSON file (best.json).")],
    out_file: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--out", help="PNG to write [default: next to the genome, .png]."),
    ] = None,
) -> None:
    """Draw a genome's network to a PNG."""
    from rtneat.experiments.plots import draw_network
    from rtneat.io.jsonio import load_genome

    try:
        genome = load_genome(genome_file)
    except RtneatError as exc:
        fail(str(exc))
    target = out_file or genome_file.with_suffix(".png")
    draw_network(genome, target, title=genome_file.name)
    typer.echo(str(target))


class SweepProgressBar:
    """A rich progress bar over a sweep's runs: done / total, and how many solved."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.progress: Progress | None = None
        self.task = None
        self.solved = 0

    def start(self, total: int, done: int, solved: int) -> None:
        if self.quiet:
            return
        self.solved = solved
        self.progress = Progress(
            TextColumn("[bold]sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("runs, {task.fields[solved]} solved"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=console,
            transient=True,
        )
        self.progress.start()
        self.task = self.progress.add_task("sweep", total=total, completed=done, solved=solved)

    def advance(self, solved: bool) -> None:
        self.solved += solved
        if self.progress is not None:
            self.progress.update(self.task, advance=1, solved=self.solved)

    def finish(self) -> None:
        if self.progress is not None:
            self.progress.stop()
            self.progress = None


@app.command()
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
    from rtneat.experiments.sweep import LocalPool, plan_sweep, run_sweep

    try:
        tasks = plan_sweep(experiments, seeds, first_seed, set_ or [])
        if scheduler is not None and workers is not None:
            fail("--workers sets the local pool; a Dask cluster has the workers started on it")
        if scheduler is not None:
            from rtneat.experiments.cluster import DaskCluster

            backend = DaskCluster(scheduler)
        else:
            backend = LocalPool(workers)
        outcome = run_sweep(tasks, out_dir, backend, SweepProgressBar(quiet))
    except KeyboardInterrupt:
        console.print(
            f"interrupted: finished runs are recorded in {out_dir}; "
            "run the same command again to continue"
        )
        raise typer.Exit(130) from None
    except RtneatError as exc:
        fail(str(exc))
    typer.echo(outcome.line())


@app.command()
def report(
    results_dir: Annotated[Path, typer.Argument(help="A sweep's --out directory.")],
    baseline: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(help="Experiment to test the others against [default: xor3, or first]."),
    ] = None,
) -> None:
    """Write report.md and plots from a sweep's results: success, medians, rank tests."""
    from rtneat.experiments.report import write_report

    try:
        path = write_report(results_dir, baseline)
    except RtneatError as exc:
        fail(str(exc))
    typer.echo(str(path))


def main() -> None:  # pragma: no cover - console script entry for `python -m rtneat`
    app(prog_name="rtneat")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
