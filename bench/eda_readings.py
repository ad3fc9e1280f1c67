"""The thesis's EDA question (issue 14, item 5): readings of §4.4 over XOR3; writes docs/results/eda/.

Run as `python bench/eda_readings.py [--seeds 20] [--workers 2]` (`make eda`). Every run is the
thesis's protocol as `make results` runs it (5000 reproductions, |P| = 50, eq. 13, solved at
0.98), so the rows compare with docs/results/xor3/report.md's other schedules. The anchors, over
`make results`'s 30 seeds: the baseline `xor3` and `xor3-eda-0-10` as specified (each agent of the
range EDA-mutated at every replacement), whose rows must be docs/results/xor3/'s exactly. Then,
for each of the thesis's three ranges, the readings below over seeds 1–`--seeds`: each a shipped
experiment or a shipped one with overrides, written as resolved TOMLs to runs/eda/configs/ and
run with `rtneat sweep`, then `rtneat report` (baseline: xor3). Rerunning continues the sweep.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from rtneat.config import ExperimentConfig
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs/results/eda"
RUNS = ROOT / "runs/eda"
RTNEAT = Path(sys.executable).parent / "rtneat"
RANGES = ("0-10", "10-30", "20-60")
ANCHORS, ANCHOR_SEEDS = ("xor3", "xor3-eda-0-10"), 30

# reading: (experiment prefix, overrides).
READINGS: dict[str, tuple[str, list[str]]] = {
    # Table 3's exploitative probability gates each agent (the shipped xor3-eda-gated-*).
    "gated": ("xor3-eda-gated", []),
    # MutateGenome moves weights only; structure stays NEAT's (children's add/remove).
    "weights-only": ("xor3-eda", ["eda.structure=false"]),
    # The thesis gives no value of power: a tenth of the way to the model, not half.
    "power-0.1": ("xor3-eda", ["eda.power=0.1"]),
}


# The same question on rtneat's own defaults, where the baseline solves: xor3-tuned alone, and
# with the EDA schedule on ranks [10 %, 30 %] as specified and gated (over `--seeds`).
ON_DEFAULTS: dict[str, list[str]] = {
    "xor3-tuned": [],
    "xor3-tuned-eda-10-30": ['schedule.kind="eda"', "schedule.exploit_range=[0.1, 0.3]"],
    "xor3-tuned-eda-gated-10-30": [
        'schedule.kind="eda"',
        "schedule.exploit_range=[0.1, 0.3]",
        "eda.gate=0.05",
    ],
}


def write_config(name: str, experiment: str, overrides: list[str], fixed: list[str]) -> Path:
    """`experiment` with `fixed` and `overrides` set, named `name` (its description says the
    overrides), as a resolved TOML in runs/eda/configs/."""
    config = load_experiment(experiment, [*fixed, *overrides])
    description = config.experiment.description
    if overrides:
        description = f"{description}; overrides: {', '.join(overrides)}"
    config = config.replace(experiment=ExperimentConfig(name, description))
    folder = RUNS / "configs"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.toml"
    path.write_text(config.to_toml(), encoding="utf-8")
    return path


def on_defaults() -> list[Path]:
    return [write_config(name, "xor3-tuned", o, []) for name, o in ON_DEFAULTS.items()]


def anchors() -> list[Path]:
    return [write_config(name, name, [], ["run.reproductions=5000"]) for name in ANCHORS]


def readings() -> list[Path]:
    """Each reading at each range; a shipped experiment keeps its name, an overridden one is
    named by its reading."""
    return [
        write_config(
            f"{prefix}-{rank_range}" + (f"-{suffix}" if overrides else ""),
            f"{prefix}-{rank_range}",
            overrides,
            ["run.reproductions=5000"],
        )
        for suffix, (prefix, overrides) in READINGS.items()
        for rank_range in RANGES
    ]


# The structure table: the final populations of a few runs of each, in-process (`Run`).
STRUCTURE = ("xor3", "xor3-eda-20-60", "xor3-eda-gated-20-60", "xor3-eda-0-10")
STRUCTURE_OVERRIDES = {"xor3-eda-20-60 weights only": ("xor3-eda-20-60", ["eda.structure=false"])}
STRUCTURE_SEEDS = (1, 2, 3)


def population_structure(name: str, overrides: list[str], seed: int) -> dict[str, float]:
    """Means over the final population of a 5000-reproduction run: genes, enabled genes,
    hidden nodes, hidden nodes lacking an enabled gene in or out, inputs with no enabled gene."""
    config = load_experiment(name, ["run.reproductions=5000", *overrides])
    run = Run(config, seed, None)
    run.advance(config.run.reproductions)
    genomes = run.checkpoint_state()["population"]["genomes"]
    rows = []
    for g in genomes:
        on = [c for c in g["connections"] if c["enabled"]]
        ins, outs = {c["in"] for c in on}, {c["out"] for c in on}
        hidden = [n["id"] for n in g["nodes"] if n["type"] == "hidden"]
        inputs = [n["id"] for n in g["nodes"] if n["type"] == "input"]
        rows.append([len(g["connections"]), len(on), len(hidden),
                     sum(h not in ins or h not in outs for h in hidden),
                     sum(i not in ins for i in inputs)])  # fmt: skip
    keys = ("genes", "enabled", "hidden", "dangling hidden", "inputs cut off")
    return dict(zip(keys, np.mean(rows, axis=0).tolist(), strict=True))


def structure_table() -> str:
    cases = {name: (name, []) for name in STRUCTURE} | STRUCTURE_OVERRIDES
    lines = ["| experiment | genes | enabled | hidden nodes | dangling hidden | inputs cut off |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for label, (name, overrides) in cases.items():
        found = [population_structure(name, overrides, seed) for seed in STRUCTURE_SEEDS]
        means = {k: float(np.mean([f[k] for f in found])) for k in found[0]}
        lines.append(f"| {label} | " + " | ".join(f"{v:.1f}" for v in means.values()) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    sweeps = ((anchors(), ANCHOR_SEEDS), (readings(), args.seeds), (on_defaults(), args.seeds))
    for paths, seeds in sweeps:
        command = [str(RTNEAT), "sweep", *map(str, paths), "--seeds", str(seeds),
                   "--out", str(RUNS), "--workers", str(args.workers), "--quiet"]  # fmt: skip
        subprocess.run(command, check=True)
    subprocess.run([str(RTNEAT), "report", str(RUNS), "--baseline", "xor3"], check=True)
    DOCS.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(RUNS / "report.md", DOCS / "sweep-report.md")
    for plot in ("fitness.png", "reproductions.png"):
        shutil.copyfile(RUNS / plot, DOCS / plot)
    (DOCS / "structure.md").write_text(
        "Final populations (means over the 50 genomes, then over seeds "
        f"{', '.join(map(str, STRUCTURE_SEEDS))}; 5000 reproductions), "
        "by `bench/eda_readings.py`:\n\n" + structure_table(),
        encoding="utf-8",
    )
    print(DOCS / "sweep-report.md")


if __name__ == "__main__":
    main()
