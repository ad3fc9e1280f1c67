"""rtneat's own defaults, tuned honestly: writes docs/results/defaults/ (issue 14).

Run as `python bench/tune_defaults.py STAGE [--workers 2]` (`make defaults` runs every stage):

- `search`: every configuration of a small random search (plus the thesis's parameters and the
  earlier xor3-tuned) on the development tasks, over the first tuning seeds;
- `refine`: the best few of the search again, on fresh tuning seeds; the best of them is chosen;
- `report`: rtneat's defaults (the task files with nothing set: `Config`'s defaults, checked to
  be the chosen configuration) against the thesis's parameters on every task, development and
  held out, over the reported seeds, which no tuning run used.

Each stage writes its configurations as TOML files (`runs/defaults/STAGE/configs/`), runs them with
`rtneat sweep` (rerunning a stage continues it) and reads back results.sqlite; `report` also runs
`rtneat report`. The tasks are fixed in docs/results/defaults/tasks/ (their role in each file).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from rtneat.analysis.report import Group, describe, group_runs
from rtneat.config import ExperimentConfig, load_config
from rtneat.sweeps.results import open_existing

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs/results/defaults"
TASKS = DOCS / "tasks"
RUNS = ROOT / "runs/defaults"
RTNEAT = Path(sys.executable).parent / "rtneat"

DEV = ("xor2", "xor3", "parity3", "mux3")
HELD_OUT = ("majority3", "adder2")
PEER = ("xor2-connected",)

# Disjoint seed ranges: tuning never sees a reported seed.
SEARCH_SEEDS, SEARCH_FIRST = 4, 1001
REFINE_SEEDS, REFINE_FIRST = 8, 2001
REPORT_SEEDS, REPORT_FIRST = 20, 1
SEARCH_RANDOM = 30  # random configurations, besides the two anchors
REFINE_TOP = 5
SPACE_SEED = 14  # the random search's Generator (issue 14)

SPACE: dict[str, list[Any]] = {
    "network.response": [1.0, 2.0, 4.9],
    "mutation.weight_mutation": ["one", "each"],
    "mutation.weight_gene_prob": [0.1, 0.3, 0.6, 0.9],
    "mutation.mutate_weight_prob": [0.6, 0.8, 1.0],
    "mutation.perturb_weight_prob": [0.8, 0.9, 0.95],
    "mutation.perturb_weight_dev": [0.1, 0.3, 0.5, 1.0, 2.0],
    "mutation.mutate_weight_dev": [1.0, 2.0, 5.0],
    "mutation.weight_bound": [0.0, 3.0, 8.0],
    "mutation.add_node_prob": [0.02, 0.05, 0.1],
    "mutation.add_connection_prob": [0.1, 0.2, 0.3],
    "population.initial_weight_distribution": ["normal", "uniform"],
    "population.initial_weight_dev": [0.5, 1.0, 2.0],
    "population.target_species": [3, 5, 8],
}

# The second round's space, written after reading search.csv: the first round's clear winners
# fixed (β = 4.9; every child's weights mutated), the rest around its best, and four keys the first
# round left at the thesis's values (crossover, its weight blend, the parent pool, m).
SPACE2: dict[str, list[Any]] = {
    "network.response": [4.9],
    "mutation.weight_mutation": ["one", "each"],
    "mutation.weight_gene_prob": [0.1, 0.3],
    "mutation.mutate_weight_prob": [0.8, 1.0],
    "mutation.perturb_weight_prob": [0.8, 0.9],
    "mutation.perturb_weight_dev": [0.5, 1.0, 2.0, 3.0],
    "mutation.mutate_weight_dev": [2.0, 5.0],
    "mutation.weight_bound": [0.0, 8.0],
    "mutation.add_node_prob": [0.1, 0.2],
    "mutation.add_connection_prob": [0.3, 0.5],
    "population.initial_weight_distribution": ["normal", "uniform"],
    "population.initial_weight_dev": [0.5, 1.0, 2.0],
    "population.target_species": [3, 5],
    "population.crossover_prob": [0.25, 0.5, 0.75],
    "mutation.weight_blend_factor": [0.5, 0.7, 1.0],
    "population.survival_threshold": [0.2, 0.4],
    "population.min_lifetime": [6.0, 12.0],
}
SEARCH2_RANDOM = 24

# The third round's space, written after reading the second's: further along its trends (larger
# steps, more new connections, less crossover, a shorter minimum lifetime, fewer species).
SPACE3: dict[str, list[Any]] = {
    **SPACE2,
    "mutation.weight_mutation": ["one"],
    "mutation.mutate_weight_prob": [1.0],
    "mutation.perturb_weight_prob": [0.8],
    "mutation.perturb_weight_dev": [2.0, 3.0, 5.0],
    "mutation.weight_bound": [0.0, 8.0],
    "mutation.add_node_prob": [0.1, 0.15],
    "mutation.add_connection_prob": [0.5, 0.8],
    "population.initial_weight_distribution": ["uniform"],
    "population.initial_weight_dev": [0.5, 1.0],
    "population.target_species": [2, 3],
    "population.crossover_prob": [0.0, 0.25, 0.5],
    "mutation.weight_blend_factor": [1.0],
    "population.survival_threshold": [0.1, 0.2],
    "population.min_lifetime": [3.0, 6.0],
}
SEARCH3_RANDOM = 16
ROUNDS = (("c", SPACE, SEARCH_RANDOM), ("d", SPACE2, SEARCH2_RANDOM), ("e", SPACE3, SEARCH3_RANDOM))
KEYS = list(SPACE2)  # every key a round searched

# The thesis's values of every searched key (table 2, §5.1); "thesis" in every table.
THESIS: dict[str, Any] = {
    "network.response": 1.0,
    "mutation.weight_mutation": "one",
    "mutation.weight_gene_prob": 0.8,
    "mutation.mutate_weight_prob": 0.6,
    "mutation.perturb_weight_prob": 0.9,
    "mutation.perturb_weight_dev": 0.1,
    "mutation.mutate_weight_dev": 5.0,
    "mutation.weight_bound": 0.0,
    "mutation.add_node_prob": 0.05,
    "mutation.add_connection_prob": 0.2,
    "population.initial_weight_distribution": "normal",
    "population.initial_weight_dev": 1.0,
    "population.target_species": 5,
    "population.crossover_prob": 0.75,
    "mutation.weight_blend_factor": 0.7,
    "population.survival_threshold": 0.4,
    "population.min_lifetime": 12.0,
}
ANCHORS = {
    "thesis": THESIS,
    "xor3-tuned-before": {**THESIS, "network.response": 4.9, "mutation.perturb_weight_dev": 0.5},
}

# The peers' figures (issue 14, README "The baseline against peers"): same protocol, |P| = 50,
# eq. 13, solved at 0.98. Task -> [(peer, figure)].
PEERS = {
    "xor2-connected": [
        ("MultiNEAT 0.12 rtNEAT (its XOR test parameters)", "20/20, median 1280"),
        ("C++ rtNEAT 1.0, target 4 species", "20/20, median 2699"),
        ("C++ rtNEAT 1.0, target 3 species", "18/20, median 1874"),
    ],
    "xor3": [
        ("MultiNEAT 0.12 rtNEAT", "18/20, median 2367"),
        ("C++ rtNEAT 1.0", "4/20"),
        ("neat-python 2.0", "1/30 within 5000"),
    ],
}
TARGET_VALUES = {"xor2": (20, 1000), "xor3": (20, 1500)}  # solved of 20, median at most
TARGETS = {
    "xor2": "20/20 solved, median <= 1000 reproductions",
    "xor3": "20/20 within 5000, median <= 1500",
}


def candidates() -> dict[str, dict[str, Any]]:
    """The anchors, then each round's configurations drawn uniformly from its space (`c00`...,
    `d00`..., `e00`...); a key a space leaves out keeps the thesis's value."""
    found = dict(ANCHORS)
    for index, (prefix, space, count) in enumerate(ROUNDS):
        rng = np.random.default_rng(SPACE_SEED + index)
        for k in range(count):
            drawn = {key: values[int(rng.integers(len(values)))] for key, values in space.items()}
            found[f"{prefix}{k:02d}"] = {**THESIS, **drawn}
    return found


def overrides(values: dict[str, Any]) -> list[str]:
    return [f"{key}={json.dumps(value)}" for key, value in values.items()]


def write_configs(
    stage: str, configs: dict[str, dict[str, Any] | None], tasks: tuple[str, ...]
) -> list[Path]:
    """One resolved TOML per (configuration, task), named `task.configuration`; None: defaults."""
    folder = RUNS / stage / "configs"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for label, values in configs.items():
        for task in tasks:
            config = load_config(TASKS / f"{task}.toml", overrides(values or {}))
            name = f"{task}.{label}"
            config = config.replace(
                experiment=ExperimentConfig(name, config.experiment.description)
            )
            path = folder / f"{name}.toml"
            path.write_text(config.to_toml(), encoding="utf-8")
            paths.append(path)
    return paths


def sweep(stage: str, paths: list[Path], seeds: int, first: int, workers: int) -> dict[str, Group]:
    out = RUNS / stage
    command = [str(RTNEAT), "sweep", *map(str, paths), "--seeds", str(seeds),
               "--first-seed", str(first), "--out", str(out), "--workers", str(workers), "--quiet"]  # fmt: skip
    subprocess.run(command, check=True)
    with open_existing(out) as db:
        return {g.label: g for g in group_runs(db.runs())}


def cost(group: Group) -> float:
    """Mean reproductions to solve over the budget (an unsolved run counts as 1)."""
    return float(np.mean(group.to_solve) / group.budget)


def score(groups: dict[str, Group], label: str, tasks: tuple[str, ...]) -> float:
    """The selection criterion: the mean over the tasks of `cost`."""
    return float(np.mean([cost(groups[f"{task}.{label}"]) for task in tasks]))


def tried_rows(
    stage: str, configs: dict[str, dict[str, Any]], groups: dict[str, Group]
) -> list[dict[str, Any]]:
    rows = []
    for label, values in configs.items():
        row: dict[str, Any] = {"stage": stage, "configuration": label}
        row.update({key: values[key] for key in KEYS})
        for task in DEV:
            g = groups[f"{task}.{label}"]
            solved = sum(r.solved for r in g.runs)
            row[f"{task} solved"] = f"{solved}/{len(g.runs)}"
            row[f"{task} cost"] = round(cost(g), 4)
        row["score"] = round(score(groups, label, DEV), 4)
        rows.append(row)
    return rows


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    path.write_text(buffer.getvalue(), encoding="utf-8")


def stage_search(workers: int) -> None:
    configs = candidates()  # both rounds: the first's runs are recorded, so only the second runs
    groups = sweep(
        "search", write_configs("search", dict(configs), DEV), SEARCH_SEEDS, SEARCH_FIRST, workers
    )
    DOCS.mkdir(parents=True, exist_ok=True)
    write_csv(DOCS / "search.csv", tried_rows("search", configs, groups))


def ranked(path: Path) -> list[tuple[str, float]]:
    with path.open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return sorted(
        ((r["configuration"], float(r["score"])) for r in rows), key=lambda x: (x[1], x[0])
    )


def stage_refine(workers: int) -> None:
    everything = candidates()
    best = [label for label, _ in ranked(DOCS / "search.csv") if label != "thesis"][:REFINE_TOP]
    configs = {label: everything[label] for label in ["thesis", *best]}
    groups = sweep(
        "refine", write_configs("refine", dict(configs), DEV), REFINE_SEEDS, REFINE_FIRST, workers
    )
    write_csv(DOCS / "refine.csv", tried_rows("refine", configs, groups))
    chosen = [label for label, _ in ranked(DOCS / "refine.csv") if label != "thesis"][0]
    lines = [
        f"# The configuration chosen by bench/tune_defaults.py refine: {chosen}",
        "# (Config's defaults)",
        "",
    ]
    sections: dict[str, dict[str, Any]] = {}
    for key, value in everything[chosen].items():
        section, name = key.split(".")
        sections.setdefault(section, {})[name] = value
    import tomli_w

    (DOCS / "chosen.toml").write_text("\n".join(lines) + tomli_w.dumps(sections), encoding="utf-8")


def chosen() -> dict[str, Any]:
    data = tomllib.loads((DOCS / "chosen.toml").read_text(encoding="utf-8"))
    return {f"{s}.{k}": v for s, values in data.items() for k, v in values.items()}


def check_defaults_are_chosen() -> None:
    """The report's "defaults" are Config's: refuse to report if they are not the chosen ones."""
    for task in DEV + HELD_OUT + PEER:
        path = TASKS / f"{task}.toml"
        if load_config(path).to_dict() != load_config(path, overrides(chosen())).to_dict():
            sys.exit(
                f"{task}: Config's defaults are not docs/results/defaults/chosen.toml; set them first"
            )


def interval(low: float, high: float, percent: bool = False) -> str:
    if percent:
        return f"[{low:.0%}, {high:.0%}]"
    return "—" if math.isnan(low) else f"[{low:g}, {high:g}]"


def stage_report(workers: int) -> None:
    check_defaults_are_chosen()
    tasks = DEV + HELD_OUT + PEER
    configs: dict[str, dict[str, Any] | None] = {"defaults": None, "thesis": THESIS}
    groups = sweep(
        "report", write_configs("report", configs, tasks), REPORT_SEEDS, REPORT_FIRST, workers
    )
    subprocess.run(
        [str(RTNEAT), "report", str(RUNS / "report"), "--baseline", "xor3.thesis"], check=True
    )
    sweep_report = (RUNS / "report/report.md").read_text(encoding="utf-8")
    (DOCS / "sweep-report.md").write_text(sweep_report, encoding="utf-8")
    for plot in ("fitness.png", "reproductions.png"):
        shutil.copyfile(RUNS / "report" / plot, DOCS / plot)
    (DOCS / "report.md").write_text(render(groups), encoding="utf-8")


def summary_rows(groups: dict[str, Group]) -> list[list[str]]:
    rows = []
    for role, tasks in (("dev", DEV), ("held-out", HELD_OUT), ("peer protocol", PEER)):
        for task in tasks:
            for label in ("defaults", "thesis"):
                s = describe(groups[f"{task}.{label}"])
                rows.append([task, role, label, f"{s.solved}/{s.runs}", interval(*s.success_ci, percent=True),
                             f"{s.median_to_solve:g}", interval(*s.median_to_solve_ci), str(s.budget)])  # fmt: skip
    return rows


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join([*lines, *("| " + " | ".join(r) + " |" for r in rows)])


def target_lines(groups: dict[str, Group]) -> str:
    """Each target, met or not, from the defaults' runs."""
    lines = []
    for task, (want_solved, want_median) in TARGET_VALUES.items():
        s = describe(groups[f"{task}.defaults"])
        met = s.solved >= want_solved and s.median_to_solve <= want_median
        lines.append(
            f"- {task}: {TARGETS[task]} — {'met' if met else 'missed'}: {s.solved}/{s.runs}, "
            f"median {s.median_to_solve:g}"
        )
    return "\n".join(lines)


def misses(groups: dict[str, Group]) -> str:
    """The defaults' unsolved runs: seed, best fitness at the budget, species, the best's size."""
    lines = []
    for task in DEV + HELD_OUT + PEER:
        for r in groups[f"{task}.defaults"].runs:
            if not r.solved and r.metrics:
                last = r.metrics[-1]
                lines.append(
                    f"| {task} | {r.seed} | {last['best_fitness']:.4f} | {last['mean_fitness']:.4f} "
                    f"| {last['species']} | {last['best_nodes']} / {last['best_connections']} |"
                )
    header = "| task | seed | best fitness | mean fitness | species | best: nodes / genes |\n|---|---|---|---|---|---|"
    return "\n".join([header, *lines])


def round_lines() -> str:
    lines = []
    for index, (prefix, space, count) in enumerate(ROUNDS):
        keys = ", ".join(
            f"`{key}` {{{', '.join(map(str, space[key]))}}}" for key in space if len(space[key]) > 0
        )
        lines.append(
            f"- round {index + 1}: {count} configurations `{prefix}00`–`{prefix}{count - 1:02d}` "
            f"(Generator seeded {SPACE_SEED + index}) from {keys}"
        )
    return "\n".join(lines)


def render(groups: dict[str, Group]) -> str:
    header = ["task", "role", "parameters", "solved", "95% Wilson", "median repr. to solve",
              "95% bootstrap CI", "budget"]  # fmt: skip
    thesis = ", ".join(f"`{key}` {json.dumps(value)}" for key, value in THESIS.items())
    defaults = "\n".join(f"- `{key} = {json.dumps(value)}`" for key, value in chosen().items())
    peers = "\n".join(
        f"- {task}: " + "; ".join(f"{peer}: {figure}" for peer, figure in found)
        for task, found in PEERS.items()
    )
    runs = sum(len(g.runs) for g in groups.values())
    searched = len(candidates()) * len(DEV) * SEARCH_SEEDS
    refined = (REFINE_TOP + 1) * len(DEV) * REFINE_SEEDS
    return f"""# rtneat's defaults against the thesis's parameters

Generated by `python bench/tune_defaults.py report` (`make defaults`) from {runs} runs over seeds
{REPORT_FIRST}–{REPORT_FIRST + REPORT_SEEDS - 1}, which no tuning run used. Every run: |P| = 50, fitness eq. 13, solved at 0.98; an
unsolved run counts at its budget in the medians. "defaults" is each task file with nothing set
(`Config`'s defaults, checked to be `chosen.toml`); "thesis" sets the thesis's value of every
searched key. Success intervals are Wilson's, median intervals percentile bootstraps
(`rtneat.analysis.stats`, as `rtneat report`).

{table(header, summary_rows(groups))}

Targets (issue 14):
{target_lines(groups)}

Peers' figures, the same protocol:
{peers}

## The defaults' unsolved runs

Their last metrics row. On XOR2 a best fitness of 0.8420 is three rows of four exact and one
wholly wrong (the mean of exp(−e²) with e = 1): a saturated network (β = 4.9, weights up to ±8)
that the whole population has converged on (mean fitness the same), with only the 2 target
species to hold anything else. The adder2 runs (16 rows, 3 outputs) end short of 0.98 with large
genomes: the budget at |P| = 50, for the thesis's parameters too.

{misses(groups)}

## The tuning

- Development tasks (tuned on): {", ".join(DEV)}. Held-out tasks, fixed before tuning and never
  tuned on: {", ".join(HELD_OUT)}; {", ".join(PEER)} is the peers' protocol (near the dev xor2, not
  tuned on). The task files are in `tasks/`.
- Search: the thesis's parameters, the earlier xor3-tuned (β = 4.9, σ = 0.5) and three rounds of
  random configurations, each on every development task over seeds
  {SEARCH_FIRST}–{SEARCH_FIRST + SEARCH_SEEDS - 1} (`search.csv`). Each later round's space was written after reading the earlier
  rounds' results (a key a round does not draw keeps the thesis's value):
{round_lines()}
- Refine: the best {REFINE_TOP} of the search and the thesis's parameters again, over fresh seeds
  {REFINE_FIRST}–{REFINE_FIRST + REFINE_SEEDS - 1} (`refine.csv`). The best there became the defaults (`chosen.toml`).
- Score (lower is better): the mean over the development tasks of mean(reproductions to solve) /
  budget, an unsolved run counting 1.
- Budget: {searched} search runs, {refined} refine runs, {runs} reported runs; |P| = 50 throughout.
- The thesis's values of the searched keys: {thesis}. Every other key is `Config`'s default,
  the thesis's value for each (speciation's "auto" intervals are its 5 at |P| = 50).

Chosen, now `Config`'s defaults:
{defaults}

`sweep-report.md` is `rtneat report` on the reported runs (Mann–Whitney U of each against the
thesis's parameters on xor3; only same-task rows compare meaningfully).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stage", choices=["search", "refine", "report", "all"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    stages = ["search", "refine", "report"] if args.stage == "all" else [args.stage]
    for stage in stages:
        {"search": stage_search, "refine": stage_refine, "report": stage_report}[stage](
            args.workers
        )


if __name__ == "__main__":
    main()
