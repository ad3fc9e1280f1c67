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
# Seeds 1–20 reported e05 and then f-species3 (round 4's choice); round 5's choice is reported on
# seeds no tuning run and no earlier report used.
REPORT_SEEDS, REPORT_FIRST = 20, 21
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

# Round 4, written after the report on e05 (a later session): XOR2 from an empty start missed its
# target (17/20 on the reported seeds, each unsolved run stuck at 0.8420). One-factor changes from
# e05 aimed at the causes the stuck runs show (`XOR2_ROUND`), each on XOR2 over 30 fresh tuning
# seeds; the best few then on every development task over 10 more (`stage_check`).
XOR2_SEEDS, XOR2_FIRST = 30, 3001
CHECK_SEEDS, CHECK_FIRST = 10, 3101
CHECK_TOP = 3
XOR2_ROUND: dict[str, dict[str, Any]] = {
    "f-e05": {},
    "f-species3": {"population.target_species": 3},
    "f-species4": {"population.target_species": 4},
    "f-bound3": {"mutation.weight_bound": 3.0},
    "f-unbounded": {"mutation.weight_bound": 0.0},
    "f-perturb2": {"mutation.perturb_weight_dev": 2.0},
    "f-node0.3": {"mutation.add_node_prob": 0.3},
    "f-survival0.4": {"population.survival_threshold": 0.4},
    "f-lifetime12": {"population.min_lifetime": 12.0},
    "f-crossover0": {"population.crossover_prob": 0.0},
}

# Round 5, written after f-species3 (round 4's choice) was reported on seeds 1–20: XOR2 20/20,
# median 777.5, but XOR3's median 1593 missed its 1500 (e05: 1096). f-species3 with one more
# change each, aimed at XOR3's speed, on XOR2 and XOR3 over fresh tuning seeds. The rule, fixed
# before these ran: among those that solve every run of both, the lowest XOR3 median whose XOR2
# median is at most 1000; f-species3 if none beats it. The report then moves to seeds 21–40,
# which no tuning run and no earlier report used.
ROUND5_SEEDS, ROUND5_FIRST = 20, 3201
ROUND5_TASKS = ("xor2", "xor3")
ROUND5: dict[str, dict[str, Any]] = {
    "g-species3": {},
    "g-lifetime12": {"population.min_lifetime": 12.0},
    "g-survival0.1": {"population.survival_threshold": 0.1},
    "g-perturb3": {"mutation.perturb_weight_dev": 3.0},
    "g-node0.2": {"mutation.add_node_prob": 0.2},
}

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
    write_chosen("refine", chosen, everything[chosen])


def write_chosen(stage: str, label: str, values: dict[str, Any]) -> None:
    lines = [
        f"# The configuration chosen by bench/tune_defaults.py {stage}: {label}",
        "# (Config's defaults)",
        "",
    ]
    sections: dict[str, dict[str, Any]] = {}
    for key, value in values.items():
        section, name = key.split(".")
        sections.setdefault(section, {})[name] = value
    import tomli_w

    (DOCS / "chosen.toml").write_text("\n".join(lines) + tomli_w.dumps(sections), encoding="utf-8")


def xor2_round() -> dict[str, dict[str, Any]]:
    """Round 4's configurations: e05 (the first defaults) with each one-factor change."""
    e05 = candidates()["e05"]
    return {label: {**e05, **change} for label, change in XOR2_ROUND.items()}


def xor2_rows(configs: dict[str, dict[str, Any]], groups: dict[str, Group]) -> list[dict[str, Any]]:
    rows = []
    for label in configs:
        s = describe(groups[f"xor2.{label}"])
        change = XOR2_ROUND.get(label, {})
        rows.append({"stage": "xor2", "configuration": label,
                     "change from e05": " ".join(f"{k}={json.dumps(v)}" for k, v in change.items()),
                     "xor2 solved": f"{s.solved}/{s.runs}", "xor2 median": s.median_to_solve,
                     "xor2 cost": round(cost(groups[f"xor2.{label}"]), 4)})  # fmt: skip
    return rows


def stage_xor2(workers: int) -> None:
    configs = xor2_round()
    paths = write_configs("xor2", dict(configs), ("xor2",))
    groups = sweep("xor2", paths, XOR2_SEEDS, XOR2_FIRST, workers)
    write_csv(DOCS / "xor2-round.csv", xor2_rows(configs, groups))


def stage_check(workers: int) -> None:
    """The best `CHECK_TOP` of round 4 (by XOR2 solved, then cost) and e05 on every development
    task over fresh seeds. The choice puts the targets first (the score, a mean cost, does not
    weigh a missed rate; e05 had the best score and missed XOR2's): the best score among those
    that solved every XOR2 run of round 4 and of the check and every XOR3 run of the check; e05
    if none did."""
    everything = candidates()
    with (DOCS / "xor2-round.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    solved = {r["configuration"]: int(r["xor2 solved"].split("/")[0]) for r in rows}
    best = sorted((r for r in rows if r["configuration"] != "f-e05"),
                  key=lambda r: (-solved[r["configuration"]], float(r["xor2 cost"])))  # fmt: skip
    round4 = xor2_round()
    configs = {"e05": everything["e05"]}
    configs.update({r["configuration"]: round4[r["configuration"]] for r in best[:CHECK_TOP]})
    groups = sweep(
        "check", write_configs("check", dict(configs), DEV), CHECK_SEEDS, CHECK_FIRST, workers
    )
    write_csv(DOCS / "check.csv", tried_rows("check", configs, groups))

    def all_solved(task: str, label: str) -> bool:
        return all(r.solved for r in groups[f"{task}.{label}"].runs)

    passing = [label for label in configs if label != "e05" and solved[label] == XOR2_SEEDS
               and all_solved("xor2", label) and all_solved("xor3", label)]  # fmt: skip
    choice = min(passing, key=lambda label: score(groups, label, DEV), default="e05")
    write_chosen("check", choice, configs[choice])


def stage_round5(workers: int) -> None:
    base = xor2_round()["f-species3"]
    configs = {label: {**base, **change} for label, change in ROUND5.items()}
    paths = write_configs("round5", dict(configs), ROUND5_TASKS)
    groups = sweep("round5", paths, ROUND5_SEEDS, ROUND5_FIRST, workers)
    rows, passing = [], []
    for label, change in ROUND5.items():
        row: dict[str, Any] = {"stage": "round5", "configuration": label,
                               "change from f-species3": " ".join(
                                   f"{k}={json.dumps(v)}" for k, v in change.items())}  # fmt: skip
        found = {task: describe(groups[f"{task}.{label}"]) for task in ROUND5_TASKS}
        for task, s in found.items():
            row[f"{task} solved"] = f"{s.solved}/{s.runs}"
            row[f"{task} median"] = s.median_to_solve
        rows.append(row)
        if (
            all(s.solved == s.runs for s in found.values())
            and found["xor2"].median_to_solve <= 1000
        ):
            passing.append((found["xor3"].median_to_solve, label))
    write_csv(DOCS / "round5.csv", rows)
    choice = min(passing, default=(0.0, "g-species3"))[1]
    write_chosen("round5", choice, configs[choice])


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
    xor2_runs = len(XOR2_ROUND) * XOR2_SEEDS
    checked = (CHECK_TOP + 1) * len(DEV) * CHECK_SEEDS
    fifth = len(ROUND5) * len(ROUND5_TASKS) * ROUND5_SEEDS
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

CartPole-v1 (`gym-cartpole`, the defaults with |P| = 150) was not in the search: it was checked
on development seeds 101–110, then run on seeds 1–10 beside neat-python 2.0 by
`python bench/gym_solve.py --seeds 10 --no-realtime`; its figures are in `cartpole.md`.

## The defaults' unsolved runs

Their last metrics row. e05's 3 unsolved XOR2 runs (seeds 8, 12, 18 of 1–20) all ended at a
best fitness of 0.8420: three rows of four exact and one wholly wrong (the mean of exp(−e²) with
e = 1), a saturated network (β = 4.9, weights up to ±8; seed 8's best had 4 of its 38 enabled
weights at the bound and most beyond ±2) that the whole population had converged on (mean
fitness the same), with only the 2 target species to hold anything else. On such a plateau no
small change moves fitness; only another species' line can. Hence round 4's one-factor changes,
of which only more target species solved every run. The adder2 runs (16 rows, 3 outputs) end
short of 0.98 with large genomes: the budget at |P| = 50, for the thesis's parameters too.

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
  {REFINE_FIRST}–{REFINE_FIRST + REFINE_SEEDS - 1} (`refine.csv`). The best there, e05, became the first defaults; reported
  on seeds 1–20 it met XOR3's target but solved XOR2 17/20, its 3 unsolved runs all stuck at
  0.8420 with 2 species.
- Round 4 (`xor2-round.csv`), written after that report: e05 and {len(XOR2_ROUND) - 1} one-factor changes of it aimed
  at what the stuck runs show (more target species, the weight bound, smaller steps, more new
  nodes, a wider parent pool, a longer minimum lifetime, no crossover), on XOR2 alone over fresh
  seeds {XOR2_FIRST}–{XOR2_FIRST + XOR2_SEEDS - 1}.
- Check (`check.csv`): the best {CHECK_TOP} of round 4 (XOR2 solved, then cost) and e05 on every development
  task over seeds {CHECK_FIRST}–{CHECK_FIRST + CHECK_SEEDS - 1}. The choice (`chosen.toml`) puts the targets first: the best
  score among those that solved every XOR2 run of round 4 and the check and every XOR3 run of
  the check (e05 had the best score, 0.2719 against 0.2766, and missed XOR2's rate; this rule
  was written after the check's results, because the score, a mean cost, does not weigh a
  missed rate).
- f-species3, reported on seeds 1–20: XOR2 20/20, median 777.5 [694.5, 936]; XOR3 20/20 but
  median 1593 [1045.5, 1865], over its 1500.
- Round 5 (`round5.csv`), written after that report: f-species3 and {len(ROUND5) - 1} one-factor changes of it
  aimed at XOR3's speed, on XOR2 and XOR3 over fresh seeds {ROUND5_FIRST}–{ROUND5_FIRST + ROUND5_SEEDS - 1}. The rule, fixed
  before they ran: of those that solve every run of both, the lowest XOR3 median whose XOR2
  median is at most 1000 (f-species3 if none beats it). This report is on seeds
  {REPORT_FIRST}–{REPORT_FIRST + REPORT_SEEDS - 1}, which no tuning run and neither earlier report used.
- Score (lower is better): the mean over the development tasks of mean(reproductions to solve) /
  budget, an unsolved run counting 1.
- Budget: {searched} search runs, {refined} refine runs, {xor2_runs} round-4 runs, {checked} check runs,
  {fifth} round-5 runs, {runs} reported runs (of this report; e05 and f-species3 had 280 each, the same
  way, on seeds 1–20);
  |P| = 50 throughout.
- The thesis's values of the searched keys: {thesis}. Every other key is `Config`'s default,
  the thesis's value for each (speciation's "auto" intervals are its 5 at |P| = 50).

Chosen, now `Config`'s defaults:
{defaults}

`sweep-report.md` is `rtneat report` on the reported runs (Mann–Whitney U of each against the
thesis's parameters on xor3; only same-task rows compare meaningfully).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "stage", choices=["search", "refine", "xor2", "check", "round5", "report", "all"]
    )
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    stages = (
        ["search", "refine", "xor2", "check", "round5", "report"]
        if args.stage == "all"
        else [args.stage]
    )
    run = {"search": stage_search, "refine": stage_refine, "xor2": stage_xor2,
           "check": stage_check, "round5": stage_round5, "report": stage_report}  # fmt: skip
    for stage in stages:
        run[stage](args.workers)


if __name__ == "__main__":
    main()
