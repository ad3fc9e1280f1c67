"""Whole-process benchmarks: what a user waits for, against baselines run in the same session.

Run as `python bench/whole_process.py [--quick]` or `make bench-process ARGS=--quick`. Every figure
is the wall time of whole processes (`subprocess.run` inside `time.perf_counter`), the median of
repeats run alternately with the baseline's (A B, B A, ...) so that a shared machine's load falls
on both. Ratios are rtneat / baseline (lower is better) for times and slopes. The baseline is
neat-python 2.0 (`neat_python_baseline.py`, |P| = 50) on the same truth table and fitness (eq. 13).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

HERE = Path(__file__).resolve().parent
RTNEAT = str(Path(sys.executable).parent / "rtneat")
BASELINE = [sys.executable, str(HERE / "neat_python_baseline.py")]
# Compiles (or loads) the core's steady-state path and every network kernel, waiting for both.
WARM_UP_CODE = (
    "import time; t = time.perf_counter();"
    " from rtneat.experiments.registry import load_experiment;"
    " from rtneat.experiments.runner import warm_up_core;"
    " warm_up_core(load_experiment('xor3')); print(time.perf_counter() - t)"
)
WARM_UP = [sys.executable, "-c", WARM_UP_CODE]
POPULATION = 50  # neat-python genomes per generation; rtneat's xor3 |P| is 50 too
GENERATIONS = 8000 // POPULATION  # as many evaluations as xor3's 8000 reproductions
UNREACHABLE = "run.stop_fitness=1.5"  # eq. 13 is at most 1: every run uses its whole budget


class Command(NamedTuple):
    argv: list[str]
    env: dict[str, str] | None = None


class Row(NamedTuple):
    name: str
    figure: float
    unit: str
    baseline_name: str = "-"
    baseline: float | None = None
    target: str = "-"
    baseline_unit: str | None = None  # when not `unit`

    @property
    def ratio(self) -> float | None:
        """rtneat / baseline."""
        return None if self.baseline is None else self.figure / self.baseline


@dataclass
class Session:
    quick: bool
    tmp: Path
    notes: list[str] = field(default_factory=list)
    medians: dict[str, float] = field(default_factory=dict)

    def out(self, name: str) -> str:
        return str(self.tmp / name)

    def repeats(self, quick: int, full: int) -> int:
        return quick if self.quick else full


def run_output(command: Command) -> str:
    """The stdout of one whole process (stopping the benchmark with its stderr if it fails)."""
    done = subprocess.run(command.argv, env=command.env, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{' '.join(command.argv)} failed ({done.returncode}):\n{done.stderr}")
    return done.stdout


def wall_seconds(command: Command) -> float:
    """Wall time of one whole process."""
    start = time.perf_counter()
    run_output(command)
    return time.perf_counter() - start


def interleaved(session: Session, commands: dict[str, Command], rounds: int) -> dict[str, float]:
    """Median wall seconds of each command over `rounds` rounds, the order reversed every other
    round; also kept in `session.medians` and the spread in the notes."""
    times: dict[str, list[float]] = {name: [] for name in commands}
    for i in range(rounds):
        names = list(commands) if i % 2 == 0 else list(reversed(commands))
        for name in names:
            times[name].append(wall_seconds(commands[name]))
    medians = {name: statistics.median(t) for name, t in times.items()}
    session.medians.update(medians)
    spread = ", ".join(f"{n} {min(t):.1f}-{max(t):.1f}" for n, t in times.items())
    session.notes.append(f"spread (min-max s over {rounds} rounds): {spread}")
    return medians


def rtneat_run(session: Session, experiment: str, out: str, *overrides: str) -> Command:
    sets = [a for o in (UNREACHABLE, *overrides) for a in ("--set", o)]
    return Command(
        [RTNEAT, "run", experiment, "--quiet", *sets, "--out", session.out(out), "--overwrite"]
    )


def neat_python(generations: int, table: str = "xor3") -> Command:
    return Command([*BASELINE, "--generations", str(generations), "--table", table])


Benchmark = Callable[[Session], list[Row]]
REGISTRY: list[Benchmark] = []


def benchmark(fn: Benchmark) -> Benchmark:
    REGISTRY.append(fn)
    return fn


@benchmark
def xor3_whole_run(session: Session) -> list[Row]:
    """`rtneat run xor3` (8000 reproductions) against neat-python's 160 generations × 50."""
    from neat_python_baseline import one_hot
    from rtneat.tasks.truth_table import parity_one_hot

    if one_hot(3) != parity_one_hot(3):
        sys.exit("the neat-python baseline's XOR3 table is not rtneat's parity_one_hot(3)")
    medians = interleaved(
        session,
        {
            "rtneat xor3": rtneat_run(session, "xor3", "xor3"),
            "neat-python": neat_python(GENERATIONS),
        },
        session.repeats(1, 5),
    )
    return [
        Row(
            "xor3 whole run, 8000 reproductions (warm cache)",
            medians["rtneat xor3"],
            "s",
            f"neat-python {GENERATIONS} gen × {POPULATION}",
            medians["neat-python"],
            "≤ 0.5×",
        )
    ]


@benchmark
def xor3_long_run(session: Session) -> list[Row]:
    """`rtneat run xor3` of 100,000 reproductions, checkpoints included, against neat-python's
    2,000 generations × 50 (issue 19: at most 0.5×)."""
    long = 100_000
    medians = interleaved(
        session,
        {
            "rtneat xor3 100k": rtneat_run(
                session, "xor3", "xor3-long", f"run.reproductions={long}"
            ),
            "neat-python 100k": neat_python(long // POPULATION),
        },
        session.repeats(1, 3),
    )
    return [
        Row(
            f"xor3 whole run, {long:,} reproductions (warm cache, checkpoints written)",
            medians["rtneat xor3 100k"],
            "s",
            f"neat-python {long // POPULATION} gen × {POPULATION}",
            medians["neat-python 100k"],
            "≤ 0.5×",
        )
    ]


@benchmark
def xor3_marginal(session: Session) -> list[Row]:
    """Slope per reproduction (1,000 → 6,000) against neat-python's per evaluation (20 → 120)."""
    medians = interleaved(
        session,
        {
            "rtneat 1000": rtneat_run(session, "xor3", "r1000", "run.reproductions=1000"),
            "rtneat 6000": rtneat_run(session, "xor3", "r6000", "run.reproductions=6000"),
            "neat-python 20": neat_python(20),
            "neat-python 120": neat_python(120),
        },
        session.repeats(1, 3),
    )
    ours = (medians["rtneat 6000"] - medians["rtneat 1000"]) / 5_000
    theirs = (medians["neat-python 120"] - medians["neat-python 20"]) / (100 * POPULATION)
    session.notes.append(
        f"fixed cost (intercept of the slope: start-up, imports, cache load, output files): "
        f"rtneat {medians['rtneat 1000'] - 1_000 * ours:.1f} s, "
        f"neat-python {medians['neat-python 20'] - 20 * POPULATION * theirs:.1f} s"
    )
    inside = {n: summary(session, f"r{n}")["wall_s"] for n in (1000, 6000)}
    session.notes.append(
        f"inside those processes (summary.json wall_s, last round): 1000 reproductions "
        f"{inside[1000]:.1f} s, 6000 {inside[6000]:.1f} s; the rest is start-up and writing outputs"
    )
    return [
        Row(
            "xor3 marginal cost (6000 - 1000 reproductions)",
            ours * 1e6,
            "µs/repro",
            "neat-python 20 → 120 gen",
            theirs * 1e6,
            "≤ 0.5×",
            "µs/eval",
        )
    ]


def index_files(directory: Path) -> int:
    return sum(1 for _ in directory.rglob("*.nbi"))


def fresh_cache(session: Session, name: str) -> dict[str, str]:
    """An environment whose compiled core lives in a new empty dir (`RTNEAT_CACHE_DIR`)."""
    cache = session.tmp / name
    cache.mkdir()
    return {**os.environ, "RTNEAT_CACHE_DIR": str(cache)}


@benchmark
def cold_cache(session: Session) -> list[Row]:
    """The xor3 run with the core's cache in a fresh empty dir (`RTNEAT_CACHE_DIR`): a first
    run on a machine, which compiles the core before it starts."""
    from rtneat.jit import cache_dir

    command = rtneat_run(session, "xor3", "cold")
    times, written = [], []
    for i in range(session.repeats(1, 2)):
        env = fresh_cache(session, f"numba-cache-{i}")
        times.append(wall_seconds(command._replace(env=env)))
        written.append(index_files(Path(env["RTNEAT_CACHE_DIR"])))
    default = index_files(cache_dir())
    session.notes.append(
        f"cold cache: the fresh RTNEAT_CACHE_DIR got {'/'.join(map(str, written))} numba index "
        f"files (so the run honours it; the warm default cache {cache_dir()} holds {default})"
    )
    if not session.quick:
        cold = run_output(Command(WARM_UP, fresh_cache(session, "numba-cache-warm-up")))
        warm = run_output(Command(WARM_UP))
        session.notes.append(
            f"the core's warm-up alone (warm_up_core on xor3, network kernels) takes "
            f"{float(cold):.1f} s into a fresh RTNEAT_CACHE_DIR, {float(warm):.2f} s from the "
            "warm cache"
        )
    return [
        Row(
            "xor3 whole run, 8000 reproductions, cold core cache",
            statistics.median(times),
            "s",
            "same, warm cache",
            session.medians["rtneat xor3"],
        )
    ]


def summary(session: Session, out: str) -> dict[str, Any]:
    return json.loads((Path(session.out(out)) / "summary.json").read_text())


def game_ticks_per_s(session: Session, agents: int, ticks: int) -> tuple[float, float, int]:
    """ticks/s from the run's summary.json, the process's wall seconds, and its reproductions."""
    out = f"game-{agents}"
    seconds = wall_seconds(
        Command(
            [RTNEAT, "game", "game-circle-100", "--headless", "--ticks", str(ticks)]
            + ["--agents", str(agents), "--out", session.out(out)]
        )
    )
    written = summary(session, out)
    return written["ticks_per_s"], seconds, written["reproductions"]


@benchmark
def game_throughput(session: Session) -> list[Row]:
    """Headless `rtneat game` at 10,000 and 100,000 agents (ticks/s of the tick loop)."""
    rows = []
    for agents, ticks, target in ((10_000, (240, 600), 300), (100_000, (5, 60), 30)):
        count = ticks[0] if session.quick else ticks[1]
        rate, seconds, births = game_ticks_per_s(session, agents, count)
        session.notes.append(
            f"game {agents:,} agents: {count} ticks, {births} reproductions, whole process "
            f"{seconds:.1f} s (start-up ≈ {seconds - count / rate:.1f} s)"
        )
        rows.append(Row(f"game headless, {agents:,} agents", rate, "ticks/s", target=f"≥ {target}"))
    return rows


def parity4_toml() -> str:
    """xor3's shipped config with a user's own table, 4-input parity, in place of [task]."""
    from neat_python_baseline import parity

    text = (resources.files("rtneat.experiments") / "configs" / "xor3.toml").read_text()
    head = text[: text.index("\n[task]")].replace('name = "xor3"', 'name = "my-parity4"')
    head = re.sub(r"(?m)^description = .*$", 'description = "4-input parity"', head)
    inputs, outputs = parity(4)
    task = f'type = "truth_table"\ninputs = {toml_rows(inputs)}\noutputs = {toml_rows(outputs)}'
    return f"{head}\n[task]\n{task}\n"


def toml_rows(table: list[list[float]]) -> str:
    return "[" + ", ".join(str([int(v) for v in row]) for row in table) + "]"


@benchmark
def user_task(session: Session) -> list[Row]:
    """A user's TOML file (4-input parity) run by `rtneat run`, against neat-python on it."""
    path = session.tmp / "my-parity4.toml"
    path.write_text(parity4_toml())
    medians = interleaved(
        session,
        {
            "rtneat parity4": rtneat_run(session, str(path), "parity4"),
            "neat-python parity4": neat_python(GENERATIONS, "parity4"),
        },
        session.repeats(1, 3),
    )
    return [
        Row(
            "user TOML, 4-input parity, 8000 reproductions",
            medians["rtneat parity4"],
            "s",
            f"neat-python {GENERATIONS} gen × {POPULATION}",
            medians["neat-python parity4"],
        )
    ]


@benchmark
def code_size(session: Session) -> list[Row]:
    from code_size import count_tree, total

    return [
        Row(
            "code lines in src/ (no docstrings, comments, blanks)",
            total(count_tree()).code,
            "lines",
        )
    ]


def print_table(rows: list[Row], notes: list[str]) -> None:
    from bench_table import print_lines

    header = ("benchmark", "rtneat", "baseline same run", "ratio", "target")
    lines = [
        (
            r.name,
            f"{r.figure:,.{0 if r.unit == 'lines' else 1}f} {r.unit}",
            r.baseline_name
            if r.baseline is None
            else f"{r.baseline_name}: {r.baseline:,.1f} {r.baseline_unit or r.unit}",
            "-" if r.ratio is None else f"{r.ratio:.2f}×",
            r.target,
        )
        for r in rows
    ]
    print_lines(header, lines, notes, " | ")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="one round each (minutes: the cold run compiles the core)",
    )
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE))
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="rtneat-bench-") as tmp:
        session = Session(args.quick, Path(tmp))
        # So that no timed process compiles: the core's xor3 path and the network kernels
        # (which a run does not wait for) are compiled into, or loaded from, the cache first.
        compile_s = wall_seconds(Command(WARM_UP))
        session.notes.append(
            f"warm-up process (compile or load the core and every numba kernel): {compile_s:.1f} s"
        )
        rows = [row for fn in REGISTRY for row in fn(session)]
    print_table(rows, session.notes)
    print(
        f"note: whole benchmark {time.perf_counter() - started:.0f} s, load {os.getloadavg()[0]:.1f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
