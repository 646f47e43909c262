"""The min-class-size rule of the appearance strategies: merge small runs into a neighbour.

Within one appearance cluster the classes are ordered along the cue (time or travel distance)
and do not overlap. A class with fewer than ``min_size`` images is merged into the adjacent class
(previous or next along the cue) that is nearest, measured as the gap between their closest
members; ties go to the previous class. Classes are processed smallest first (earliest first
among equal sizes), and a merged class that is still too small is considered again, until every
class has at least ``min_size`` images or only one class is left.
"""

from __future__ import annotations

import heapq

import numpy as np


def merge_small_neighbours(
    lo: np.ndarray, hi: np.ndarray, sizes: np.ndarray, min_size: int
) -> np.ndarray:
    """Which class each of G ordered classes ends up in after merging the small ones.

    Args:
        lo: ``(G,)`` float cue of the first member of each class, non-decreasing.
        hi: ``(G,)`` float cue of the last member, with ``hi[g] <= lo[g + 1]``.
        sizes: ``(G,)`` int number of members, each >= 1.
        min_size: classes below this size are merged away (if another class exists).

    Returns:
        ``(G,)`` int64: for each class, the index of the surviving class it belongs to
        (a survivor maps to itself). O(G log G).
    """
    g_total = len(sizes)
    size = [int(s) for s in sizes]
    first = [float(v) for v in lo]
    last = [float(v) for v in hi]
    prev = list(range(-1, g_total - 1))
    nxt = list(range(1, g_total + 1))
    if g_total:
        nxt[-1] = -1
    owner = list(range(g_total))
    alive = [True] * g_total
    heap = [(size[g], g) for g in range(g_total) if size[g] < min_size]
    heapq.heapify(heap)
    n_alive = g_total
    while heap and n_alive > 1:
        s, g = heapq.heappop(heap)
        if not alive[g] or s != size[g]:
            continue  # stale entry: merged away or grown since it was pushed
        p, n = prev[g], nxt[g]
        if p == -1:
            target = n
        elif n == -1:
            target = p
        else:
            target = p if first[g] - last[p] <= first[n] - last[g] else n
        size[target] += size[g]
        first[target] = min(first[target], first[g])
        last[target] = max(last[target], last[g])
        alive[g] = False
        owner[g] = target
        if p != -1:
            nxt[p] = n
        if n != -1:
            prev[n] = p
        n_alive -= 1
        if size[target] < min_size:
            heapq.heappush(heap, (size[target], target))
    result = np.empty(g_total, dtype=np.int64)
    for g in range(g_total):
        root = g
        while owner[root] != root:
            root = owner[root]
        result[g] = root
        owner[g] = root  # path compression
    return result
