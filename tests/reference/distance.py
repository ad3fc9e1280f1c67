"""The reference compatibility distance between two genomes (dict-based)."""

from __future__ import annotations

from rtneat.genome.genome import Genome


def compatibility_distance(a: Genome, b: Genome, c1: float, c2: float, c3: float) -> float:
    """Compatibility distance δ = c1·E/N + c2·D/N + c3·W̄ (thesis eq. 9; Stanley 2002 eq. 1).

    E counts excess genes (innovations beyond the other genome's newest), D disjoint genes, W̄ is the
    mean absolute weight difference of matching genes and N the gene count of the larger genome.
    """
    ca, cb = a.connections, b.connections
    if not ca and not cb:
        return 0.0
    weight_diff = 0.0
    matching = 0
    for inn, gene in ca.items():
        other = cb.get(inn)
        if other is not None:
            weight_diff += abs(gene.weight - other.weight)
            matching += 1
    mismatched = len(ca) + len(cb) - 2 * matching
    excess = 0
    if mismatched and ca and cb:
        newest_a, newest_b = max(ca), max(cb)
        cutoff = min(newest_a, newest_b)
        newer = ca if newest_a > newest_b else cb
        excess = sum(1 for inn in newer if inn > cutoff)
    elif mismatched:
        excess = mismatched  # one genome is empty: every gene of the other is excess
    disjoint = mismatched - excess
    n = max(len(ca), len(cb))
    mean_weight = weight_diff / matching if matching else 0.0
    return (c1 * excess + c2 * disjoint) / n + c3 * mean_weight
