"""Plots of a run: fitness and species over reproductions; a drawing of a network."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from rtneat.genome.genes import NodeType
from rtneat.genome.genome import Genome, topological_order

# Figures are built without pyplot: no global figure registry or GUI backend to import (a third
# of matplotlib's import time), and safe to draw from any thread. savefig renders with Agg.


def plot_fitness(metrics: Sequence[dict[str, Any]], path: Path, title: str) -> None:
    """Best and mean raw fitness (left axis) and species count (right axis) over reproductions."""
    x = [row["reproduction"] for row in metrics]
    fig = Figure(figsize=(8, 4.5), dpi=100)
    ax = fig.add_subplot()
    ax.plot(x, [row["best_fitness"] for row in metrics], label="best fitness", color="tab:blue")
    ax.plot(x, [row["mean_fitness"] for row in metrics], label="mean fitness", color="tab:orange")
    ax.set_xlabel("reproductions")
    ax.set_ylabel("fitness")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    species_ax = ax.twinx()
    species_ax.plot(
        x, [row["species"] for row in metrics], label="species", color="tab:green", alpha=0.5
    )
    species_ax.set_ylabel("species")
    lines = ax.get_lines() + species_ax.get_lines()
    ax.legend(lines, [str(line.get_label()) for line in lines], loc="lower right")
    fig.tight_layout()
    fig.savefig(path)


def _layers(genome: Genome) -> dict[int, int]:
    """Depth of each node: inputs and bias at 0, outputs on the last layer."""
    edges = [(c.in_node, c.out_node) for c in genome.connections.values()]
    order = topological_order(genome.nodes, edges) or list(genome.nodes)
    depth = dict.fromkeys(genome.nodes, 0)
    incoming: dict[int, list[int]] = {n: [] for n in genome.nodes}
    for a, b in edges:
        incoming[b].append(a)
    for n in order:
        if incoming[n] and genome.mode == "feedforward":
            depth[n] = 1 + max(depth[a] for a in incoming[n])
        elif genome.nodes[n].type == NodeType.HIDDEN:
            depth[n] = max(depth[n], 1)
    last = max([depth[n] for n in genome.nodes] + [1]) + 0
    for n in genome.output_ids:
        depth[n] = max(last, 1)
    return depth


def draw_network(genome: Genome, path: Path, title: str = "") -> None:
    """Nodes by layer (inputs left, outputs right); green positive and red negative weights,
    line width by |weight|, dashed for disabled genes."""
    depth = _layers(genome)
    columns: dict[int, list[int]] = {}
    for n in genome.nodes:
        columns.setdefault(depth[n], []).append(n)
    pos = {}
    for d, members in columns.items():
        for i, n in enumerate(members):
            pos[n] = (d, (i + 1) / (len(members) + 1))
    fig = Figure(figsize=(2 + 1.6 * len(columns), 4.5), dpi=100)
    ax = fig.add_subplot()
    top = max([abs(c.weight) for c in genome.connections.values()] + [1e-9])
    for c in genome.connections.values():
        (x0, y0), (x1, y1) = pos[c.in_node], pos[c.out_node]
        ax.annotate(
            "",
            xy=(x1, y1),
            xytext=(x0, y0),
            arrowprops={
                "arrowstyle": "-|>",
                "color": "tab:green" if c.weight >= 0 else "tab:red",
                "lw": 0.5 + 3.0 * abs(c.weight) / top,
                "linestyle": "-" if c.enabled else ":",
                "alpha": 0.8 if c.enabled else 0.3,
                "shrinkA": 9,
                "shrinkB": 9,
                "connectionstyle": "arc3,rad=0.08",
            },
        )
    colours = {"input": "#9ecae1", "bias": "#dddddd", "output": "#fdae6b", "hidden": "#c7e9c0"}
    for n, node in genome.nodes.items():
        x, y = pos[n]
        ax.scatter([x], [y], s=500, color=colours[node.type], edgecolors="black", zorder=3)
        label = "b" if node.type == NodeType.BIAS else str(n)
        ax.text(x, y, label, ha="center", va="center", fontsize=9, zorder=4)
    ax.set_xlim(-0.5, max(columns) + 0.5)
    ax.set_ylim(0, 1)
    ax.axis("off")
    ax.set_title(title or f"{len(genome.nodes)} nodes, {len(genome.connections)} connections")
    fig.tight_layout()
    fig.savefig(path)
