"""Helpers of the operator tests: genomes grown by the reference NEAT (`reference`), their rows
in a genome store, the two registry forms, and the invariants every genome keeps.

Importable as `helpers` from any test, as `reference` is: pytest puts tests/ on `sys.path`
for the top-level conftest.py.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from reference.crossover import crossover
from reference.innovation import InnovationRegistry
from reference.neat import NEATMutator
from rtneat.config import ExploitMutationConfig, MutationConfig
from rtneat.genome.genes import ACTIVATIONS, NodeGene, NodeType
from rtneat.genome.genome import (
    Genome,
    Mode,
    first_hidden_id,
    initial_genome,
    topological_order,
    validate_genome,
)
from rtneat.genome.innovation import Registry, registry_from_dict, registry_to_dict
from rtneat.genome.store import (
    ACTIVATION_CODES,
    GenomeStore,
    get_genome,
    new_store,
    put_genome,
    reserve,
)
from rtneat.mutation.neat import MAX_NEW_GENES, MAX_NEW_NODES, MutationParams, mutation_params

MODES: tuple[Mode, ...] = ("feedforward", "recurrent")

# The thesis's mutators, as its experiments state them (rtneat's own defaults differ).
TABLE_2 = MutationConfig(
    add_connection_prob=0.2,
    remove_connection_prob=0.1,
    add_node_prob=0.05,
    remove_node_prob=0.0,
    remove_node_threshold=0,
    mutate_state_prob=0.0,
    mutate_weight_prob=0.6,
    perturb_weight_prob=0.9,
    perturb_weight_dev=0.1,
    mutate_weight_mean=0.0,
    mutate_weight_dev=5.0,
    weight_blend_factor=0.7,
    weight_mutation="one",
    weight_gene_prob=0.8,
    weight_bound=0.0,
)
TABLE_3 = ExploitMutationConfig(
    **{
        **dataclasses.asdict(TABLE_2),
        "add_connection_prob": 0.02,
        "remove_connection_prob": 0.01,
        "add_node_prob": 0.0,
        "mutate_weight_prob": 0.05,
    }
)

GROWTH = MutationConfig(
    add_connection_prob=0.7,
    remove_connection_prob=0.2,
    add_node_prob=0.5,
    remove_node_prob=0.2,
    remove_node_threshold=2,
    mutate_state_prob=0.2,
    mutate_weight_prob=0.6,
)


@functools.cache
def _population(
    seed: int, mode: Mode, inputs: int, outputs: int, count: int, mixed: bool
) -> tuple[tuple[Genome, ...], dict]:
    rng = np.random.default_rng(seed)
    registry = InnovationRegistry(next_node=first_hidden_id(inputs, outputs))

    def activation(plain: str) -> str:
        return str(rng.choice(ACTIVATIONS)) if mixed else plain

    def response(plain: float) -> float:
        return float(rng.choice([1.0, 0.5, 4.9])) if mixed else plain

    genomes = [
        initial_genome(
            inputs,
            outputs,
            registry,
            rng,
            connected=bool(rng.integers(2)),
            activation=activation("sigmoid"),
            response=response(1.0),
            mode=mode,
        )
        for _ in range(count)
    ]
    mutators = [
        NEATMutator(GROWTH, registry, activation("tanh"), response(0.5)) for _ in range(count)
    ]
    for _ in range(5):
        for genome, mutator in zip(genomes, mutators, strict=True):
            for _ in range(int(rng.integers(4))):
                mutator.mutate(genome, rng)
        for k in range(count // 3):
            a, b = (genomes[int(i)] for i in rng.choice(count, 2, replace=False))
            a.fitness, b.fitness = float(rng.integers(2)), float(rng.integers(2))
            genomes[k] = crossover(a, b, 0.7)
    for genome in genomes:
        genome.fitness = None
        validate_genome(genome)
    empty = initial_genome(inputs, outputs, registry, rng, connected=False, mode=mode)
    return (*genomes, empty), registry.to_dict()


def population(
    seed: int,
    mode: Mode = "feedforward",
    *,
    inputs: int = 3,
    outputs: int = 2,
    count: int = 10,
    mixed: bool = False,
) -> tuple[list[Genome], InnovationRegistry]:
    """Genomes of one run grown by the reference NEAT mutator and crossed over, plus one
    connectionless genome last, and the run's reference registry; fresh copies on each call.

    Crossover children of equal parents take the other parent's nodes last, so hidden nodes come
    in odd orders. `mixed`: random activations and responses for outputs and hidden nodes.
    """
    genomes, registry = _population(seed, mode, inputs, outputs, count, mixed)
    return [g.copy() for g in genomes], InnovationRegistry.from_dict(registry)


def two_hidden_nodes() -> dict[int, NodeGene]:
    """Input 0, bias 1, output 2 and hidden nodes 3 and 4 (the nodes of thesis fig. 17)."""
    return {
        0: NodeGene(0, NodeType.INPUT, "identity"),
        1: NodeGene(1, NodeType.BIAS, "identity"),
        2: NodeGene(2, NodeType.OUTPUT),
        3: NodeGene(3, NodeType.HIDDEN),
        4: NodeGene(4, NodeType.HIDDEN),
    }


def core_registry(registry: InnovationRegistry) -> Registry:
    """The shipped registry equal to a reference one (pairs in the same first-seen order)."""
    return registry_from_dict(registry.to_dict())


def reference_registry(registry: Registry) -> InnovationRegistry:
    return InnovationRegistry.from_dict(registry_to_dict(registry))


def params_of(
    config: MutationConfig, mode: Mode, activation: str = "sigmoid", response: float = 1.0
) -> MutationParams:
    return mutation_params(config, ACTIVATION_CODES[activation], response, mode == "recurrent")


def store_holding(genomes: list[Genome], *, spare: int = 0, mutations: int = 1) -> GenomeStore:
    """A store with `genomes` in rows 0.. and `spare` empty rows after them, with room in every
    row for `mutations` calls of `mutate_row` on its largest genome, or a crossover of any two."""
    store = new_store(len(genomes) + spare, 1, 1)
    for row, genome in enumerate(genomes):
        store = put_genome(store, row, genome)
    return make_room(store, mutations)


def make_room(store: GenomeStore, mutations: int = 1) -> GenomeStore:
    """Room in every row for `mutations` mutations of the largest row, or a crossover of any
    two rows (the child holds at most both parents' genes and nodes)."""
    genes, nodes = int(store.conn_count.max()), int(store.node_count.max())
    return reserve(
        store,
        max(genes + MAX_NEW_GENES * mutations, 2 * genes),
        max(nodes + MAX_NEW_NODES * mutations, 2 * nodes),
    )


def weight_bits(genome: Genome) -> list[int]:
    """Each weight's IEEE-754 bits in gene order, so -0.0 and 0.0 differ."""
    return [int(np.float64(c.weight).view(np.int64)) for c in genome.connections.values()]


def assert_same_genome(got: Genome, want: Genome) -> None:
    """Equal genes in the same dict order, weights equal to the bit."""
    assert got == want
    assert list(got.nodes.items()) == list(want.nodes.items())
    assert list(got.connections.items()) == list(want.connections.items())
    assert weight_bits(got) == weight_bits(want)


def assert_invariants(genome: Genome) -> None:
    """Every genome invariant: `validate_genome` (the check file loading uses), spelled out."""
    validate_genome(genome)
    pairs = [(c.in_node, c.out_node) for c in genome.connections.values()]
    assert len(pairs) == len(set(pairs)), "duplicate node pair"
    for a, b in pairs:
        assert a in genome.nodes and b in genome.nodes, "gene refers to a missing node"
        assert genome.nodes[b].type not in (NodeType.INPUT, NodeType.BIAS), "gene into a source"
        if genome.mode == "feedforward":
            assert genome.nodes[a].type != NodeType.OUTPUT, "gene out of an output"
    if genome.mode == "feedforward":
        assert topological_order(genome.nodes, pairs) is not None, "cycle over all genes"


def assert_row_invariants(
    store: GenomeStore, row: int, registry: Registry, mode: Mode, fixed: int
) -> Genome:
    """The row's genome keeps every invariant, its marks are the registry's, and its eq. 9 view
    (`sort_row`) is current; `fixed`: the count of input, bias and output nodes. The genome."""
    genome = get_genome(store, row, mode)
    assert_invariants(genome)
    marks = registry_to_dict(registry)
    innovation = {(a, b): i for a, b, i in marks["connections"]}
    for c in genome.connections.values():
        assert innovation[(c.in_node, c.out_node)] == c.innovation, "not the registry's mark"
    assert all(0 <= i < marks["next_innovation"] for i in genome.connections)
    assert all(n < marks["next_node"] for n in genome.nodes), "a node id not handed out"
    types = [n.type for n in genome.nodes.values()]
    assert NodeType.HIDDEN not in types[:fixed] and types[fixed:].count(NodeType.HIDDEN) == len(
        types[fixed:]
    ), "fixed nodes first, then hidden ones"
    n = int(store.conn_count[row])
    inn, weight = store.inn[row, :n], store.weight[row, :n]
    order = np.argsort(inn)
    assert store.sorted_inn[row, :n].tolist() == inn[order].tolist()
    assert store.sorted_weight[row, :n].tolist() == weight[order].tolist()
    assert store.rank[row, order].tolist() == list(range(n))
    return genome
