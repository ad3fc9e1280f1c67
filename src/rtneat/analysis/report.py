"""`rtneat report DIR`: report.md and plots from a sweep's results.sqlite.

Runs are grouped by experiment and config hash (one experiment swept with two different `--set`
values gives two groups, labelled `name@hash`). Every number is deterministic: the bootstrap draws
from a Generator seeded by the group's label, with a fixed number of resamples.
"""

from __future__ import annotations

import math
import re
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtneat.analysis import stats
from rtneat.errors import RtneatError
from rtneat.io.jsonio import atomic_path, write_text
from rtneat.sweeps.results import RESULTS_FILE, RunRecord, open_existing

REPORT_FILE = "report.md"
FITNESS_PLOT = "fitness.png"
REPRODUCTIONS_PLOT = "reproductions.png"
DEFAULT_BASELINE = "xor3"


class ReportError(RtneatError):
    """A report cannot be made from these results (none recorded, unknown baseline)."""


@dataclass(frozen=True)
class Group:
    """The runs of one experiment under one resolved config."""

    label: str
    runs: list[RunRecord]

    @property
    def budget(self) -> int:
        return self.runs[0].budget

    @property
    def to_solve(self) -> np.ndarray:
        return stats.reproductions_to_solve(
            [r.solved for r in self.runs], [r.reproductions for r in self.runs], self.budget
        )


@dataclass(frozen=True)
class GroupStats:
    label: str
    config_hash: str
    runs: int
    solved: int
    budget: int
    success_ci: tuple[float, float]
    median_to_solve: float
    median_to_solve_ci: tuple[float, float]
    median_final_fitness: float
    u: float | None = None
    p: float | None = None
    p_holm: float | None = None


def group_runs(records: list[RunRecord]) -> list[Group]:
    """Groups by (experiment, config hash), sorted by label."""
    by_key: dict[tuple[str, str], list[RunRecord]] = {}
    for record in records:
        by_key.setdefault((record.experiment, record.config_hash), []).append(record)
    hashes: dict[str, int] = {}
    for experiment, _ in by_key:
        hashes[experiment] = hashes.get(experiment, 0) + 1
    groups = [
        Group(name if hashes[name] == 1 else f"{name}@{digest[:8]}", runs)
        for (name, digest), runs in by_key.items()
    ]
    return sorted(groups, key=lambda g: g.label)


def choose_baseline(labels: list[str], requested: str | None) -> str:
    if requested is None:
        return DEFAULT_BASELINE if DEFAULT_BASELINE in labels else labels[0]
    if requested not in labels:
        raise ReportError(
            f"--baseline: {requested!r} is not in these results ({', '.join(labels)})"
        )
    return requested


def final_fitness(record: RunRecord) -> float:
    """Best fitness at the budget: the last metrics row (a run that solved early keeps it)."""
    return float(record.metrics[-1]["best_fitness"]) if record.metrics else math.nan


def describe(group: Group) -> GroupStats:
    solved = sum(r.solved for r in group.runs)
    to_solve = group.to_solve
    return GroupStats(
        label=group.label,
        config_hash=group.runs[0].config_hash,
        runs=len(group.runs),
        solved=solved,
        budget=group.budget,
        success_ci=stats.wilson_interval(solved, len(group.runs)),
        median_to_solve=float(np.median(to_solve)),
        median_to_solve_ci=stats.bootstrap_median_ci(to_solve, zlib.crc32(group.label.encode())),
        median_final_fitness=float(np.median([final_fitness(r) for r in group.runs])),
    )


def compare(groups: list[Group], baseline: str) -> list[GroupStats]:
    """Each group's statistics, with Mann–Whitney U against the baseline, Holm-adjusted."""
    described = {g.label: describe(g) for g in groups}
    reference = next(g for g in groups if g.label == baseline).to_solve
    tests = {
        g.label: stats.mann_whitney(g.to_solve, reference) for g in groups if g.label != baseline
    }
    adjusted = dict(zip(tests, stats.holm_adjust([p for _, p in tests.values()]), strict=True))
    result = []
    for label, s in described.items():
        if label in tests:
            u, p = tests[label]
            s = GroupStats(**{**s.__dict__, "u": u, "p": p, "p_holm": adjusted[label]})
        result.append(s)
    return result


# -- rendering -------------------------------------------------------------------------------
def _count(value: float) -> str:
    if math.isnan(value):
        return "n/a"
    return f"{value:.0f}" if value == int(value) else f"{value:.1f}"


def _pvalue(value: float | None) -> str:
    if value is None:
        return "—"
    return f"{value:.2e}" if value < 1e-3 else f"{value:.3f}"


def table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table padded to equal column widths, so it also reads as plain text."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    rule = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(header), rule, *(line(r) for r in rows)])


def results_table(rows: list[GroupStats], baseline: str) -> str:
    header = [
        "experiment",
        "runs",
        "solved",
        "success [95% Wilson]",
        "median repr. to solve [95% CI]",
        "median best fitness at budget",
        "U vs baseline",
        "p",
        "p (Holm)",
    ]
    body = []
    for s in rows:
        low, high = s.success_ci
        c_low, c_high = s.median_to_solve_ci
        body.append(
            [
                s.label + (" (baseline)" if s.label == baseline else ""),
                str(s.runs),
                str(s.solved),
                f"{s.solved / s.runs:.0%} [{low:.0%}, {high:.0%}]",
                f"{_count(s.median_to_solve)} [{_count(c_low)}, {_count(c_high)}]",
                f"{s.median_final_fitness:.4f}",
                "—" if s.u is None else f"{s.u:.1f}",
                _pvalue(s.p),
                _pvalue(s.p_holm),
            ]
        )
    return table(header, body)


def runs_table(groups: list[Group]) -> str:
    header = ["experiment", "config hash", "seeds", "budget (reproductions)", "stop fitness"]
    body = []
    for g in groups:
        seeds = sorted(r.seed for r in g.runs)
        span = f"{seeds[0]}–{seeds[-1]}" if len(seeds) == seeds[-1] - seeds[0] + 1 else f"{seeds}"
        stop = g.runs[0].config.get("run", {}).get("stop_fitness", "")
        body.append([g.label, g.runs[0].config_hash, span, str(g.budget), str(stop)])
    return table(header, body)


def render(groups: list[Group], rows: list[GroupStats], baseline: str, source: Path) -> str:
    comparisons = sum(s.p is not None for s in rows)
    total = sum(s.runs for s in rows)
    return f"""# Sweep report

{total} runs of {len(groups)} experiments from `{source}`. Baseline: **{baseline}**.

{results_table(rows, baseline)}

- **success**: runs that reached their stop fitness within the budget; the interval is the
  Wilson score interval (z = 1.96).
- **reproductions to solve**: a run that did not solve is counted at its budget, so a median
  equal to the budget means at least half the runs did not solve. The interval is a percentile
  bootstrap of the median ({stats.BOOTSTRAP_RESAMPLES} resamples, numpy Generator seeded from
  the experiment's label, so this report is the same every time).
- **best fitness at budget**: the population's best fitness in each run's last metrics row (a run
  that solved early keeps its last value).
- **U, p**: two-sided Mann–Whitney U test of reproductions-to-solve against the baseline
  (U of the experiment); p (Holm) is Holm–Bonferroni adjusted over the {comparisons}
  comparison(s).

## Runs

{runs_table(groups)}

## Plots

![median best fitness over reproductions]({FITNESS_PLOT})

Median best fitness over reproductions, band between the 25th and 75th percentiles over seeds;
runs that stopped early carry their last value forward.

![reproductions to solve]({REPRODUCTIONS_PLOT})

Reproductions to solve (unsolved runs at the budget, marked by the dashed line).
"""


def family(label: str) -> str:
    """An experiment's family: its name without trailing numeric parts (xor3-explore-10 →
    xor3-explore), so variants of one schedule share a panel."""
    return re.sub(r"(-\d+)+$", "", label.split("@")[0])


def plot_fitness_bands(groups: list[Group], path: Path, baseline: str | None = None) -> None:
    """Median best fitness over reproductions with an interquartile band per experiment.

    With more than four experiments, one panel per family, the baseline drawn in each.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reference = next((g for g in groups if g.label == baseline), None)
    families: dict[str, list[Group]] = {}
    for group in groups:
        if group is not reference or len(groups) <= 4:
            families.setdefault(family(group.label) if len(groups) > 4 else "", []).append(group)
    panels = list(families.items())
    columns = 1 if len(panels) == 1 else 2
    rows = math.ceil(len(panels) / columns)
    fig, axes = plt.subplots(
        rows,
        columns,
        figsize=(9 if columns == 1 else 12, 5 if rows == 1 else 3.4 * rows),
        dpi=100,
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    colours = plt.get_cmap("tab10")
    for ax, (name, members) in zip(axes.flat, panels, strict=False):
        shown = members if reference is None or reference in members else [reference, *members]
        for i, group in enumerate(shown):
            reps = {row["reproduction"] for r in group.runs for row in r.metrics}
            grid = np.array(sorted(reps | {group.budget}))
            curves = np.array(
                [stats.carried_forward(r.metrics, grid, "best_fitness") for r in group.runs]
            )
            q25, median, q75 = stats.quartile_band(curves)
            colour = "black" if group is reference else colours(i % colours.N)
            ax.plot(grid, median, color=colour, label=f"{group.label} ({len(group.runs)} runs)")
            ax.fill_between(grid, q25, q75, color=colour, alpha=0.15, linewidth=0)
        ax.set_title(name or "Best fitness over reproductions", fontsize="medium")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize="small")
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("reproductions")
    for ax in axes[:, 0]:
        ax.set_ylabel("best fitness (median, IQR)")
    fig.tight_layout()
    with atomic_path(path) as temporary:  # readers never see half a PNG
        fig.savefig(temporary)
    plt.close(fig)


def plot_reproductions(groups: list[Group], path: Path) -> None:
    """Box plots of reproductions to solve per experiment, the budget dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(groups) + 2), 5), dpi=100)
    ax.boxplot([g.to_solve for g in groups], tick_labels=[g.label for g in groups])
    for i, group in enumerate(groups, start=1):
        ax.hlines(group.budget, i - 0.4, i + 0.4, colors="tab:red", linestyles="dashed")
    ax.set_ylabel("reproductions to solve (unsolved at budget)")
    ax.set_title("Reproductions to solve")
    ax.grid(axis="y", alpha=0.3)
    plt.setp(ax.get_xticklabels(), rotation=30, ha="right")
    fig.tight_layout()
    with atomic_path(path) as temporary:  # readers never see half a PNG
        fig.savefig(temporary)
    plt.close(fig)


def write_report(results_dir: Path, baseline: str | None = None) -> Path:
    """Write report.md, fitness.png and reproductions.png into `results_dir`."""
    with open_existing(results_dir) as db:
        records = db.runs()
    if not records:
        raise ReportError(f"{results_dir}: the results file holds no finished run yet")
    groups = group_runs(records)
    chosen = choose_baseline([g.label for g in groups], baseline)
    rows = compare(groups, chosen)
    plot_fitness_bands(groups, results_dir / FITNESS_PLOT, chosen)
    plot_reproductions(groups, results_dir / REPRODUCTIONS_PLOT)
    target = results_dir / REPORT_FILE
    write_text(target, render(groups, rows, chosen, Path(RESULTS_FILE)))
    return target
