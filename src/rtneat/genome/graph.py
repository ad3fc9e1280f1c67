"""The graph toolkit of genomes: reachability, topological order, ancestors, back edges and the
pairs add-connection may join, over plain arrays, compiled (numba).

One implementation for every caller: the compiled operators call these on a store row's
arrays, and the edge callers (the validator, network building, plots) on arrays built from a
`Genome`. Nodes are numbered by position 0..m-1 (their order in the genome), except where a
function says it takes node labels (ids): `reaches`, `back_edges` and `gene_back_edges`.
"""

from __future__ import annotations

import numpy as np

from rtneat.jit import jit

SCAN_BELOW = 32  # fewer node ids are searched one by one; more through a sorted copy


@jit
def positions(ids: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The position in `ids` (distinct node ids) of each of `values` (all present)."""
    m = ids.shape[0]
    if m >= SCAN_BELOW:
        order = np.argsort(ids)
        return order[np.searchsorted(ids[order], values)]
    found = np.empty(values.shape[0], dtype=np.int64)
    for i in range(values.shape[0]):
        k = 0
        while k < m - 1 and ids[k] != values[i]:
            k += 1
        found[i] = k
    return found


@jit
def adjacency(sp: np.ndarray, dp: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Adjacency lists: node k's successors are `following[starts[k]:starts[k + 1]]`, in edge
    order."""
    starts = np.zeros(m + 1, dtype=np.int64)
    for a in sp:
        starts[a + 1] += 1
    for k in range(m):
        starts[k + 1] += starts[k]
    fill = starts[:-1].copy()
    following = np.empty(sp.shape[0], dtype=np.int64)
    for e in range(sp.shape[0]):
        following[fill[sp[e]]] = dp[e]
        fill[sp[e]] += 1
    return starts, following


@jit
def topological_order(sp: np.ndarray, dp: np.ndarray, m: int) -> np.ndarray:
    """Kahn's order of nodes 0..m-1 under the edges `sp[e] → dp[e]`: a stack of ready nodes,
    the first ready node taken first, each node's successors made ready in edge order. Shorter
    than m when the edges hold a cycle (the nodes on and after it are left out)."""
    starts, following = adjacency(sp, dp, m)
    indegree = np.zeros(m, dtype=np.int64)
    for b in dp:
        indegree[b] += 1
    stack = np.empty(m, dtype=np.int64)
    top = 0
    for k in range(m - 1, -1, -1):
        if indegree[k] == 0:
            stack[top] = k
            top += 1
    order = np.empty(m, dtype=np.int64)
    placed = 0
    while top > 0:
        top -= 1
        k = stack[top]
        order[placed] = k
        placed += 1
        for j in range(starts[k], starts[k + 1]):
            b = following[j]
            indegree[b] -= 1
            if indegree[b] == 0:
                stack[top] = b
                top += 1
    return order[:placed]


@jit
def ancestors(sp: np.ndarray, dp: np.ndarray, m: int) -> np.ndarray:
    """`ancestors[k, b]`: a path leads from node position b to k over the edges `sp[e] → dp[e]`.

    Kahn's order, so a node's ancestors are complete when it is taken. The graph is acyclic
    (feed-forward); a node on a cycle would keep too few ancestors.
    """
    starts, following = adjacency(sp, dp, m)
    indegree = np.zeros(m, dtype=np.int64)
    for b in dp:
        indegree[b] += 1
    ancestors = np.zeros((m, m), dtype=np.bool_)
    stack = np.empty(m, dtype=np.int64)
    top = 0
    for k in range(m):
        if indegree[k] == 0:
            stack[top] = k
            top += 1
    while top > 0:
        top -= 1
        k = stack[top]
        for j in range(starts[k], starts[k + 1]):
            b = following[j]
            for a in range(m):  # a loop: `ancestors[b] |= ancestors[k]` copies the row first
                ancestors[b, a] |= ancestors[k, a]
            ancestors[b, k] = True
            indegree[b] -= 1
            if indegree[b] == 0:
                stack[top] = b
                top += 1
    return ancestors


@jit
def free_pair_matrix(can_source: np.ndarray, can_target: np.ndarray, sp: np.ndarray,
                     dp: np.ndarray, recurrent: bool) -> np.ndarray:  # fmt: skip
    """`free[k, b]`: a new gene may join node positions k → b: k may be a source, b a target,
    no gene joins them yet (enabled or not), and, feed-forward, k ≠ b and the new edge closes
    no cycle over the edges `sp[e] → dp[e]` (b is no ancestor of k). Recurrent: self-loops and
    cycles too. Row-major order is sources in node order, each source's targets in node order.
    """
    m = can_source.shape[0]
    if recurrent:
        blocked = np.zeros((m, m), dtype=np.bool_)
    else:
        blocked = ancestors(sp, dp, m)  # a→b closes a cycle iff b is an ancestor of a
    for e in range(sp.shape[0]):
        blocked[sp[e], dp[e]] = True  # already connected, enabled or not
    free = np.zeros((m, m), dtype=np.bool_)
    for k in range(m):
        if not can_source[k]:
            continue
        for b in range(m):
            free[k, b] = can_target[b] and not blocked[k, b] and (recurrent or b != k)
    return free


@jit
def reaches(src: np.ndarray, dst: np.ndarray, count: int, start: int, target: int) -> bool:
    """Whether the first `count` edges `src[e] → dst[e]` (node labels) lead from `start` to
    `target` (a node reaches itself)."""
    if start == target:
        return True
    stack = [start]
    seen = {start}
    while len(stack) > 0:
        node = stack.pop()
        for g in range(count):
            if src[g] == node:
                nxt = dst[g]
                if nxt == target:
                    return True
                if nxt not in seen:
                    seen.add(nxt)
                    stack.append(nxt)
    return False


@jit
def back_edges(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """A recurrent network's back edges, the edges `src[e] → dst[e]` (node labels) taken in
    the order given: an edge whose target already leads to its source over the edges kept
    before it (a self-loop included) is a back edge, read from the previous step; the others
    are kept. One flag per edge."""
    count = src.shape[0]
    back = np.zeros(count, dtype=np.bool_)
    kept_src = np.empty(count, dtype=np.int64)
    kept_dst = np.empty(count, dtype=np.int64)
    kept = 0
    for e in range(count):
        if reaches(kept_src, kept_dst, kept, dst[e], src[e]):
            back[e] = True
        else:
            kept_src[kept] = src[e]
            kept_dst[kept] = dst[e]
            kept += 1
    return back


@jit
def gene_back_edges(inn: np.ndarray, src: np.ndarray, dst: np.ndarray,
                    enabled: np.ndarray) -> np.ndarray:  # fmt: skip
    """Which of a recurrent genome's genes are back edges (`back_edges` over its enabled genes
    taken in innovation order); one flag per gene, in gene order."""
    order = np.argsort(inn)
    chosen = np.empty(order.shape[0], dtype=np.int64)
    count = 0
    for g in order:
        if enabled[g]:
            chosen[count] = g
            count += 1
    chosen = chosen[:count]
    back = np.zeros(inn.shape[0], dtype=np.bool_)
    back[chosen] = back_edges(src[chosen], dst[chosen])
    return back
