"""Each species' members in order, kept through a tick, so that a replacement's choices (thesis
§2.9 steps 2–4) cost what the species they touch cost, not a pass over the population.

Fitness and ages change between ticks (the task writes them); within a tick only the
replacements change the population: a removed agent leaves its species, and its slot's child,
unscored (fitness 0, age 0), joins one. So the order is built once a tick, the first time a
replacement asks for it (`ensure_order`), and then kept up to date: the removed agent's entries
are marked gone, and the children are listed apart (`added`), since they all have fitness 0.

The choices read it exactly as the definitions say, ties included (`evolution.core`):
- the worst eligible agent: per species, its eligible members by raw fitness, worst first and
  ties to the lower slot (`asc`): dividing by the species' size keeps that order, and equal
  quotients of different fitness values are looked for explicitly;
- eq. 12's species fitness: the sum of its members' fitness in slot order (`by_slot`, with the
  partial sums before each entry, `partial`, so a removal re-adds only the members after it);
  a removal also subtracts its fitness from an approximate sum with a proven error bound
  (`approximate_sum`), which decides eq. 12's draw unless the draw falls within the bound of a
  boundary, so the exact sums are rarely needed;
- the parents: the members by raw fitness, best first and ties to the lower slot (`desc`).

A task that writes fitness or ages without a tick passing calls `forget_order`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.jit import jit
from rtneat.structs import Struct, struct

NOT_BUILT = -1
MERGE_SORT_BELOW = 512  # smaller populations are ranked by a merge sort; larger by a radix sort
EPSILON = 2.0**-52  # twice the unit roundoff of float64: the error bounds' unit


@struct
class SpeciesOrder(Struct):
    """The tick's order of every species alive when it was built (list li = `list_of[id]`).

    - `desc[desc_start[li]:desc_start[li + 1]]`: all members, the best raw fitness first, ties to
      the lower slot;
    - `asc[asc_start[li]:asc_start[li + 1]]`: the members eligible when built (age ≥ m), the worst
      first, ties to the lower slot; `asc_next[j]` the entry where the next higher fitness
      starts; `cursor[li]` the first entry that may not be gone;
    - `by_slot[slot_start[li]:slot_start[li + 1]]`: all members in slot order, `partial[j]` the
      sum of fitness before entry j, `sums[li]` the whole sum, valid from entry `dirty[li]` on
      only when `dirty[li]` is below the list's end; `built_sum[li]` the sum when built,
      `approx[li]` it less the fitness of each removed member, `removals[li]` their count.

    Per slot: `desc_at` and `slot_at` (its entries, -1 if unlisted), `value` (its fitness when
    built) and `gone` (removed this tick). The tick's changes: `removed[:removed_count[0]]` the `desc` entries of the removed
    members, `added[:added_count[0]]` the children's slots. `built[0]` is the tick it holds
    (`NOT_BUILT`: to be built), `lists[0]` how many lists, `list_ids` their species ids.
    """

    built: np.ndarray
    lists: np.ndarray
    list_of: np.ndarray
    list_ids: np.ndarray
    desc: np.ndarray
    desc_start: np.ndarray
    desc_at: np.ndarray
    asc: np.ndarray
    asc_start: np.ndarray
    asc_next: np.ndarray
    cursor: np.ndarray
    by_slot: np.ndarray
    slot_start: np.ndarray
    slot_at: np.ndarray
    partial: np.ndarray
    sums: np.ndarray
    dirty: np.ndarray
    built_sum: np.ndarray
    approx: np.ndarray
    removals: np.ndarray
    value: np.ndarray
    gone: np.ndarray
    removed: np.ndarray
    removed_count: np.ndarray
    added: np.ndarray
    added_count: np.ndarray


def new_order(size: int, ids: int) -> SpeciesOrder:
    """An order to be built, for `size` slots and species ids below `ids`."""
    lists = size + 3

    def ints(n: int) -> np.ndarray:
        return np.zeros(n, dtype=np.int64)

    return SpeciesOrder(
        np.array([NOT_BUILT], dtype=np.int64),
        ints(1),
        np.full(ids, -1, dtype=np.int64),
        ints(lists),
        ints(size),
        ints(lists + 1),
        ints(size),
        ints(size),
        ints(lists + 1),
        ints(size),
        ints(lists),
        ints(size),
        ints(lists + 1),
        ints(size),
        np.zeros(size),
        np.zeros(lists),
        ints(lists),
        np.zeros(lists),
        np.zeros(lists),
        ints(lists),
        np.zeros(size),
        np.zeros(size, dtype=np.bool_),
        ints(size),
        ints(1),
        ints(size),
        ints(1),
    )


def widen_order(order: SpeciesOrder, ids: int) -> SpeciesOrder:
    """The order with room for species ids below `ids`."""
    list_of = np.full(ids, -1, dtype=np.int64)
    list_of[: order.list_of.shape[0]] = order.list_of
    return order._replace(list_of=list_of)


@jit
def forget_order(order: Any) -> None:
    """The order is out of date (fitness, ages or species changed otherwise than by a
    replacement): the next replacement builds it again."""
    order.built[0] = NOT_BUILT


@jit
def best_first(fitness: Any) -> Any:
    """Slots by raw fitness, best first, ties to the lower slot (a stable sort of −f)."""
    size = fitness.shape[0]
    if size < MERGE_SORT_BELOW:
        return np.argsort(-(fitness + 0.0), kind="mergesort")
    # A stable LSD radix sort of the fitness's bits (f ≥ 0, so they order as the values; +0.0
    # makes −0.0 equal 0.0) from the slots in descending order, ascending, then reversed.
    keys = (fitness + 0.0).view(np.int64)
    counts = np.zeros((8, 256), dtype=np.int64)
    for i in range(size):
        key = keys[i]
        for d in range(8):
            counts[d, (key >> (8 * d)) & 255] += 1
    order = np.arange(size - 1, -1, -1)
    spare = np.empty(size, dtype=np.int64)
    for d in range(8):
        if counts[d, (keys[0] >> (8 * d)) & 255] == size:
            continue  # every key has this digit
        start = np.zeros(256, dtype=np.int64)
        for b in range(1, 256):
            start[b] = start[b - 1] + counts[d, b - 1]
        for i in range(size):
            slot = order[i]
            b = (keys[slot] >> (8 * d)) & 255
            spare[start[b]] = slot
            start[b] += 1
        order, spare = spare, order
    return order[::-1].copy()


@jit
def build_order(species: Any, fitness: Any, age: Any, min_lifetime: float, tick: int) -> None:
    """The tick's order of the species as they are (see `SpeciesOrder`)."""
    order = species.order
    of, pos = species.of, species.pos
    list_of, list_ids = order.list_of, order.list_ids
    desc, desc_start, desc_at = order.desc, order.desc_start, order.desc_at
    asc, asc_start, asc_next = order.asc, order.asc_start, order.asc_next
    by_slot, slot_start, slot_at = order.by_slot, order.slot_start, order.slot_at
    partial, sums = order.partial, order.sums
    size = of.shape[0]
    for li in range(order.lists[0]):
        list_of[list_ids[li]] = -1
    lists = species.count[0]
    order.lists[0] = lists
    for k in range(lists):
        list_ids[k] = species.ids[k]
        list_of[species.ids[k]] = k
    ranked = best_first(fitness)
    # Counting sorts by list, stable: `desc` from the ranking, `by_slot` from slot order,
    # `asc` from the ranking's equal-fitness runs taken last to first, each run in order.
    desc_start[: lists + 1] = 0
    asc_start[: lists + 1] = 0
    for slot in range(size):
        if of[slot] >= 0:
            desc_start[pos[of[slot]] + 1] += 1
            if age[slot] >= min_lifetime:
                asc_start[pos[of[slot]] + 1] += 1
    for li in range(lists):
        desc_start[li + 1] += desc_start[li]
        asc_start[li + 1] += asc_start[li]
    slot_start[: lists + 1] = desc_start[: lists + 1]
    fill = desc_start[:lists].copy()
    slot_at[:] = -1
    desc_at[:] = -1
    order.gone[:] = False
    for slot in range(size):
        if of[slot] >= 0:
            li = pos[of[slot]]
            j = fill[li]
            fill[li] += 1
            by_slot[j] = slot
            slot_at[slot] = j
            partial[j] = sums[li] if j > slot_start[li] else 0.0
            sums[li] = partial[j] + fitness[slot]
    for li in range(lists):
        order.dirty[li] = slot_start[li + 1]
        if slot_start[li + 1] == slot_start[li]:
            sums[li] = 0.0
        order.built_sum[li] = sums[li]
        order.approx[li] = sums[li]
        order.removals[li] = 0
    order.value[:] = fitness
    fill[:] = desc_start[:lists]
    for i in range(size):
        slot = ranked[i]
        if of[slot] >= 0:
            li = pos[of[slot]]
            desc[fill[li]] = slot
            desc_at[slot] = fill[li]
            fill[li] += 1
    fill[:] = asc_start[:lists]
    end = size
    while end > 0:
        start = end - 1
        value = fitness[ranked[start]]
        while start > 0 and fitness[ranked[start - 1]] == value:
            start -= 1
        for i in range(start, end):
            slot = ranked[i]
            if of[slot] >= 0 and age[slot] >= min_lifetime:
                li = pos[of[slot]]
                asc[fill[li]] = slot
                fill[li] += 1
        end = start
    for li in range(lists):
        order.cursor[li] = asc_start[li]
        last = asc_start[li + 1]
        for j in range(last - 1, asc_start[li] - 1, -1):
            if j + 1 == last or fitness[asc[j + 1]] != fitness[asc[j]]:
                asc_next[j] = j + 1
            else:
                asc_next[j] = asc_next[j + 1]
    order.removed_count[0] = 0
    order.added_count[0] = 0
    order.built[0] = tick


@jit(inline=True)
def ensure_order(species: Any, agents: Any, min_lifetime: float) -> None:
    """Build the order unless it holds this tick already."""
    if species.order.built[0] != agents.ticks[0]:
        build_order(species, agents.fitness, agents.age, min_lifetime, agents.ticks[0])


@jit(inline=True)
def note_removed(order: Any, slot: int, sid: int) -> None:
    """The slot's agent left species `sid`."""
    if order.built[0] == NOT_BUILT:
        return
    if order.desc_at[slot] >= 0 and not order.gone[slot]:
        order.gone[slot] = True
        order.removed[order.removed_count[0]] = order.desc_at[slot]
        order.removed_count[0] += 1
        li = order.list_of[sid]
        order.dirty[li] = min(order.dirty[li], order.slot_at[slot])
        order.approx[li] -= order.value[slot]
        order.removals[li] += 1
        return
    count = order.added_count[0]  # a child of this tick removed again
    for i in range(count):
        if order.added[i] == slot:
            order.added[i] = order.added[count - 1]
            order.added_count[0] = count - 1
            return


@jit(inline=True)
def note_added(order: Any, slot: int) -> None:
    """A child (fitness 0) joined a species in the slot."""
    if order.built[0] == NOT_BUILT:
        return
    order.added[order.added_count[0]] = slot
    order.added_count[0] += 1


@jit(inline=True)
def worst_listed(species: Any, fitness: Any) -> int:
    """The first slot of the lowest f / |species| among the listed eligible agents not gone;
    -1 if none is left."""
    order = species.order
    asc, asc_next, gone = order.asc, order.asc_next, order.gone
    best, found = np.inf, -1
    for k in range(species.count[0]):
        sid = species.ids[k]
        li = order.list_of[sid]
        if li < 0:
            continue
        size = species.members[sid]
        end = order.asc_start[li + 1]
        j = order.cursor[li]
        while j < end and gone[asc[j]]:
            j += 1
        order.cursor[li] = j
        if j == end:
            continue
        value = fitness[asc[j]] / size
        slot = asc[j]
        group = asc_next[j]
        while group < end:  # a higher fitness whose quotient rounds to the same value
            stop = asc_next[group]
            h = group
            while h < stop and gone[asc[h]]:
                h += 1
            if h < stop:
                if fitness[asc[h]] / size != value:
                    break
                slot = min(slot, asc[h])
            group = stop
        if found < 0 or value < best or (value == best and slot < found):
            best, found = value, slot
    return found


@jit(inline=True)
def species_sum(species: Any, fitness: Any, sid: int) -> float:
    """The sum of the species' raw fitness in slot order (its children add 0)."""
    order = species.order
    li = order.list_of[sid]
    if li < 0:
        return 0.0
    end = order.slot_start[li + 1]
    j = order.dirty[li]
    if j < end:
        partial, by_slot, gone = order.partial, order.by_slot, order.gone
        total = partial[j]
        for i in range(j, end):
            partial[i] = total
            slot = by_slot[i]
            if not gone[slot]:
                total += fitness[slot]
        order.sums[li] = total
        order.dirty[li] = end
    return order.sums[li]


@jit(inline=True)
def approximate_sum(species: Any, sid: int) -> tuple[float, float]:
    """`species_sum` within a bound: (value, bound) with |value − species_sum| ≤ bound, 0 when
    the value is exact. Fitness is ≥ 0, so every recursive sum of the n members errs by at most
    (n − 1)·u·Σf (u the unit roundoff, Higham's γ): the sum when built, the exact sum after r
    removals, and their difference, r more roundings, together by (2n + r + 4)·u·Σf."""
    order = species.order
    li = order.list_of[sid]
    if li < 0:
        return 0.0, 0.0
    end = order.slot_start[li + 1]
    if order.dirty[li] >= end:
        return order.sums[li], 0.0
    n = end - order.slot_start[li]
    bound = (2 * n + order.removals[li] + 4) * EPSILON * order.built_sum[li]
    return order.approx[li], bound


@jit
def member_at(species: Any, fitness: Any, sid: int, rank: int) -> int:
    """The species' member at `rank` (0: the best raw fitness; ties to the lower slot)."""
    order = species.order
    li = order.list_of[sid]
    children = np.empty(order.added_count[0], dtype=np.int64)
    n = 0
    for i in range(order.added_count[0]):
        if species.of[order.added[i]] == sid:
            children[n] = order.added[i]
            n += 1
    children = np.sort(children[:n])
    if li < 0:
        return children[rank]
    desc, gone = order.desc, order.gone
    start, end = order.desc_start[li], order.desc_start[li + 1]
    removed = np.empty(order.removed_count[0], dtype=np.int64)
    r = 0
    for i in range(order.removed_count[0]):
        if start <= order.removed[i] < end:
            removed[r] = order.removed[i]
            r += 1
    removed = np.sort(removed[:r])
    at = start + rank  # the rank-th entry not gone
    for j in removed:
        if j <= at:
            at += 1
    if n == 0 or (at < end and fitness[desc[at]] > 0.0):
        return desc[at]
    # Among the fitness-0 members: the listed ones not gone and the children, by slot.
    zero = end
    while zero > start and fitness[desc[zero - 1]] == 0.0:
        zero -= 1
    ahead = zero - start
    for j in removed:
        if j < zero:
            ahead -= 1
    want = rank - ahead
    i, c = zero, 0
    while True:
        while i < end and gone[desc[i]]:
            i += 1
        if c < n and (i == end or children[c] < desc[i]):
            pick = children[c]
            c += 1
        else:
            pick = desc[i]
            i += 1
        if want == 0:
            return pick
        want -= 1
    return -1  # not reached: the rank is below the species' size
