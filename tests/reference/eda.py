"""The EDA mutator: mutation toward a probability model of good genomes (thesis §2.11, §4.4).

The model is a probability vector over connection genes (thesis fig. 14), one entry per node pair
`(in, out)`: how often the pair exists among the model's genomes (p), and the mean μ and standard
deviation σ of its weight there. Keying by node pair is keying by innovation number, because the
run's registry maps each pair to exactly one innovation; the pair is what structural mutation
needs (both ends must be nodes of the mutated genome), and the innovation is kept beside it.

A gene exists whether enabled or disabled (a disabled gene still blocks a cycle in feed-forward
mode), and σ is the population deviation (ddof 0), so one genome gives σ = 0.

Convention (as for `NEATMutator`): `mutate(genome, rng)` changes the genome in place, drawing
every random choice from `rng`, and returns the names of what it changed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rtneat.genome.genes import ConnectionGene
from rtneat.genome.genome import Genome, valid_new_pairs

Pair = tuple[int, int]


@dataclass
class GeneStats:
    """Running statistics of one connection key: Welford's count, mean and M2 of its weight."""

    innovation: int
    count: int = 0
    mean: float = 0.0
    m2: float = 0.0

    def add(self, weight: float) -> None:
        self.count += 1
        delta = weight - self.mean
        self.mean += delta / self.count
        self.m2 += delta * (weight - self.mean)

    @property
    def deviation(self) -> float:
        """Population standard deviation σ of the weights seen (ddof 0)."""
        return math.sqrt(max(self.m2, 0.0) / self.count) if self.count else 0.0


@dataclass
class EDAModel:
    """The probability-vector model: genomes seen and per-pair statistics, in first-seen order."""

    genomes: int = 0
    genes: dict[Pair, GeneStats] = field(default_factory=dict)

    def add(self, genome: Genome) -> None:
        self.genomes += 1
        for gene in sorted(genome.connections.values()):  # innovation order: reproducible sums
            pair = (gene.in_node, gene.out_node)
            stats = self.genes.get(pair)
            if stats is None:
                stats = self.genes[pair] = GeneStats(gene.innovation)
            stats.add(gene.weight)

    def existence(self, pair: Pair) -> float:
        """Probability p that the model's genomes hold a gene for `pair` (0 when never seen)."""
        stats = self.genes.get(pair)
        return stats.count / self.genomes if stats is not None and self.genomes else 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON form; floats round-trip exactly, so a resumed model continues bit for bit."""
        return {
            "genomes": self.genomes,
            "genes": [
                [a, b, s.innovation, s.count, s.mean, s.m2] for (a, b), s in self.genes.items()
            ],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EDAModel:
        genes = {
            (int(a), int(b)): GeneStats(int(inn), int(n), float(mean), float(m2))
            for a, b, inn, n, mean, m2 in data["genes"]
        }
        return cls(int(data["genomes"]), genes)


@dataclass
class EDAMutator:
    """Mutates genomes toward the model; `power` ∈ [0, 1] sets how far (thesis fig. 19).

    With `structure`, connections also follow the existence probabilities scaled by power: a gene
    the genome holds is removed with probability (1 − p)·power (p = 0 for a pair the model never
    saw), and a model pair the genome lacks is added with probability p·power when it is a valid
    new pair for this genome (both ends are its nodes, and feed-forward stays acyclic: the same
    `valid_new_pairs` rule as NEAT's add-connection), enabled, with its weight drawn from N(μ, σ).
    """

    power: float
    structure: bool = True
    model: EDAModel = field(default_factory=EDAModel)

    def __post_init__(self) -> None:
        if not 0.0 <= self.power <= 1.0:
            raise ValueError(f"power {self.power} is not in [0, 1]")

    def build_model(self, genomes: Iterable[Genome], reset: bool = True) -> EDAModel:
        """Estimate the model from `genomes` (thesis §4.4 BuildModel); `reset=False` adds to it.

        Building from A and then adding B equals building from A followed by B at once, bit for
        bit: both run the same Welford updates in the same order.
        """
        if reset:
            self.model = EDAModel()
        for genome in genomes:
            self.model.add(genome)
        return self.model

    def mutate(self, genome: Genome, rng: np.random.Generator) -> list[str]:
        """Thesis §4.4 MutateGenome: weights, then removals, then additions (see the class)."""
        if self.power == 0.0 or self.model.genomes == 0:
            return []  # power 0 is no influence at all; an empty model knows nothing
        applied = []
        if self._mutate_weights(genome, rng):
            applied.append("eda_weights")
        if self.structure:
            removed = self._remove_connections(genome, rng)
            if removed:
                applied.append("eda_remove_connection")
            if self._add_connections(genome, rng, removed):
                applied.append("eda_add_connection")
        return applied

    def _mutate_weights(self, genome: Genome, rng: np.random.Generator) -> bool:
        """w ← N(w + power·(μ − w), power·σ) for every gene whose pair is in the model (fig. 19)."""
        genes = [
            g for g in genome.connections.values() if (g.in_node, g.out_node) in self.model.genes
        ]
        if not genes:
            return False
        noise = rng.standard_normal(len(genes))
        for gene, z in zip(genes, noise, strict=True):
            stats = self.model.genes[(gene.in_node, gene.out_node)]
            loc = gene.weight + self.power * (stats.mean - gene.weight)
            weight = loc + self.power * stats.deviation * float(z)
            genome.connections[gene.innovation] = gene._replace(weight=weight)
        return True

    def _remove_connections(self, genome: Genome, rng: np.random.Generator) -> set[Pair]:
        """Remove each gene with probability (1 − p)·power, in innovation order."""
        genes = sorted(genome.connections.values())
        if not genes:
            return set()
        draws = rng.random(len(genes))
        removed = set()
        for gene, u in zip(genes, draws, strict=True):
            pair = (gene.in_node, gene.out_node)
            if u < (1.0 - self.model.existence(pair)) * self.power:
                del genome.connections[gene.innovation]
                removed.add(pair)
        return removed

    def _add_connections(
        self, genome: Genome, rng: np.random.Generator, removed: set[Pair]
    ) -> bool:
        """Add each valid model pair the genome lacks with probability p·power, in innovation order.

        Validity is checked again after every addition, since a new edge can close a cycle for the
        next one; pairs removed by this same call are not added back.
        """
        held = genome.pairs()
        candidates = sorted(
            (stats.innovation, pair)
            for pair, stats in self.model.genes.items()
            if pair not in removed
            and pair not in held
            and stats.innovation not in genome.connections
        )
        if not candidates:
            return False
        valid = set(valid_new_pairs(genome))
        added = False
        for innovation, pair in candidates:
            if pair not in valid:
                continue
            if rng.random() >= self.model.existence(pair) * self.power:
                continue
            stats = self.model.genes[pair]
            weight = stats.mean + stats.deviation * float(rng.standard_normal())
            genome.connections[innovation] = ConnectionGene(
                innovation, pair[0], pair[1], weight, True
            )
            valid = set(valid_new_pairs(genome))
            added = True
        return added
