"""The campus path network: a jittered grid of footpaths and roads, with loops, a few curved
paths, diagonals across open quads and dead-end spurs.

Coordinates are metres, ``x`` north and ``y`` east (the NCLT convention of
:mod:`vpcframe.types`). The grid's node ``(i, j)`` (``i`` along x, ``j`` along y) has index
``i * (blocks_y + 1) + j``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vpcframe_synthetic.presets import WorldPreset

#: Edge kinds.
FOOTPATH, ROAD, SPUR = 0, 1, 2
#: Path widths in metres by kind.
WIDTH_M = {FOOTPATH: 3.5, ROAD: 7.0, SPUR: 3.0}


@dataclass(frozen=True)
class Block:
    """One cell of the path grid.

    Attributes:
        index: ``(i, j)`` grid cell.
        corners: ``(4, 2)`` corner positions: nodes ``(i, j), (i+1, j), (i+1, j+1), (i, j+1)``.
        kind: ``"buildings"``, ``"quad"`` (open lawn with trees) or ``"parking"``.
    """

    index: tuple[int, int]
    corners: np.ndarray
    kind: str


@dataclass(frozen=True)
class PathNetwork:
    """Footpaths and roads as an undirected graph whose edges are polylines.

    Attributes:
        nodes: ``(V, 2)`` float64 node positions.
        edges: ``(E, 2)`` int64 node ids ``(a, b)``.
        polylines: E arrays ``(P_e, 2)``, the edge's centre line from node ``a`` to node ``b``
            (endpoints included).
        kinds: ``(E,)`` int64 :data:`FOOTPATH`, :data:`ROAD` or :data:`SPUR`.
        widths: ``(E,)`` float64 path width in metres.
        blocks: the grid cells between the paths.
    """

    nodes: np.ndarray
    edges: np.ndarray
    polylines: tuple[np.ndarray, ...]
    kinds: np.ndarray
    widths: np.ndarray
    blocks: tuple[Block, ...] = field(default=())

    @property
    def lengths(self) -> np.ndarray:
        """``(E,)`` length of each edge's polyline in metres."""
        return np.array([_polyline_length(p) for p in self.polylines])

    def incident(self) -> list[list[tuple[int, int]]]:
        """For each node, the ``(edge, other node)`` pairs of its edges, sorted by edge id."""
        out: list[list[tuple[int, int]]] = [[] for _ in range(len(self.nodes))]
        for e, (a, b) in enumerate(self.edges):
            out[a].append((e, int(b)))
            out[b].append((e, int(a)))
        return out

    def directed_polyline(self, edge: int, start: int) -> np.ndarray:
        """The polyline of ``edge`` oriented to begin at node ``start``."""
        a, b = self.edges[edge]
        if start == a:
            return self.polylines[edge]
        if start == b:
            return self.polylines[edge][::-1]
        raise ValueError(f"node {start} is not an end of edge {edge}")

    def sample_points(self, step_m: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Points every ``step_m`` along every edge and the edge id of each: ``(Q, 2), (Q,)``."""
        pts, ids = [], []
        for e, line in enumerate(self.polylines):
            p = resample_polyline(line, step_m)
            pts.append(p)
            ids.append(np.full(len(p), e))
        return np.concatenate(pts), np.concatenate(ids)


def _polyline_length(line: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())


def resample_polyline(line: np.ndarray, step_m: float) -> np.ndarray:
    """Points of ``line`` ``(P, 2)`` at arc-length spacing ``<= step_m``, endpoints kept."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(np.ceil(s[-1] / step_m)) + 1)
    q = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(q, s, line[:, 0]), np.interp(q, s, line[:, 1])], axis=1)


def _connected(n_nodes: int, edges: list[tuple[int, int]]) -> bool:
    adj: list[list[int]] = [[] for _ in range(n_nodes)]
    for a, b in edges:
        adj[a].append(b)
        adj[b].append(a)
    seen = {0}
    stack = [0]
    while stack:
        for m in adj[stack.pop()]:
            if m not in seen:
                seen.add(m)
                stack.append(m)
    return len(seen) == n_nodes


def make_network(preset: WorldPreset, rng: np.random.Generator) -> PathNetwork:
    """Generate the path network of a campus of ``preset.blocks_x × preset.blocks_y`` blocks.

    The outer ring is a road; interior lines are footpaths, a few removed (never disconnecting
    the graph or leaving a grid node with fewer than two paths) and a few bent. Open quads get
    a diagonal path; a few dead-end spurs lead out of the campus (out-and-back segments).
    """
    bx, by, size = preset.blocks_x, preset.blocks_y, preset.block_size_m
    xs = np.concatenate([[0.0], np.cumsum(size * rng.uniform(0.8, 1.2, bx))])
    ys = np.concatenate([[0.0], np.cumsum(size * rng.uniform(0.8, 1.2, by))])
    ny = by + 1
    nodes = np.array([[x, y] for x in xs for y in ys], dtype=np.float64)
    nodes += rng.uniform(-0.07, 0.07, nodes.shape) * size

    def nid(i: int, j: int) -> int:
        return i * ny + j

    edges: list[tuple[int, int]] = []
    kinds: list[int] = []
    for i in range(bx + 1):
        for j in range(by + 1):
            for di, dj in ((1, 0), (0, 1)):
                ii, jj = i + di, j + dj
                if ii > bx or jj > by:
                    continue
                on_ring = (di == 1 and j in (0, by)) or (dj == 1 and i in (0, bx))
                edges.append((nid(i, j), nid(ii, jj)))
                kinds.append(ROAD if on_ring else FOOTPATH)

    # Remove a few interior paths (irregular blocks), keeping loops and connectivity.
    n_remove = int(round(0.12 * sum(k == FOOTPATH for k in kinds)))
    removed: set[int] = set()
    for e in rng.permutation(len(edges)):
        if len(removed) >= n_remove:
            break
        if kinds[e] != FOOTPATH:
            continue
        trial = [ed for k, ed in enumerate(edges) if k != e and k not in removed]
        deg = np.bincount(np.array(trial).ravel(), minlength=len(nodes))
        a, b = edges[e]
        if deg[a] >= 2 and deg[b] >= 2 and _connected(len(nodes), trial):
            removed.add(int(e))
    kept = [k for k in range(len(edges)) if k not in removed]
    edges = [edges[k] for k in kept]
    kinds = [kinds[k] for k in kept]

    # Block kinds: mostly buildings, some open quads, a parking lot on bigger campuses.
    n_blocks = bx * by
    block_kinds = ["buildings"] * n_blocks
    order = rng.permutation(n_blocks)
    n_quads = max(1, int(round(0.22 * n_blocks)))
    n_parking = int(round(0.08 * n_blocks)) if n_blocks >= 6 else 0
    for k in order[:n_quads]:
        block_kinds[k] = "quad"
    for k in order[n_quads:n_quads + n_parking]:
        block_kinds[k] = "parking"
    blocks = []
    for i in range(bx):
        for j in range(by):
            corners = nodes[[nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)]]
            blocks.append(Block((i, j), corners, block_kinds[i * by + j]))

    polylines = [nodes[[a, b]] for a, b in edges]
    # Bend some footpaths: a displaced midpoint makes a gentle curve.
    for e, (a, b) in enumerate(edges):
        if kinds[e] == FOOTPATH and rng.random() < 0.3:
            pa, pb = nodes[a], nodes[b]
            d = pb - pa
            normal = np.array([d[1], -d[0]]) / np.linalg.norm(d)
            off = rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.10) * size
            polylines[e] = np.stack([pa, pa + 0.5 * d + off * normal, pb])

    # Diagonals across open quads (new crossings, more loops).
    for blk in blocks:
        if blk.kind == "quad" and rng.random() < 0.8:
            i, j = blk.index
            if rng.random() < 0.5:
                a, b = nid(i, j), nid(i + 1, j + 1)
            else:
                a, b = nid(i + 1, j), nid(i, j + 1)
            edges.append((a, b))
            kinds.append(FOOTPATH)
            polylines.append(nodes[[a, b]])

    # Dead-end spurs leaving the campus from boundary nodes (never from a corner).
    boundary = [(i, j) for i in range(bx + 1) for j in range(by + 1)
                if (i in (0, bx)) != (j in (0, by))]
    n_spurs = min(len(boundary), max(1, n_blocks // 5))
    node_list = [p for p in nodes]
    for k in rng.permutation(len(boundary))[:n_spurs]:
        i, j = boundary[k]
        outward = np.array([-1.0 if i == 0 else 1.0 if i == bx else 0.0,
                            -1.0 if j == 0 else 1.0 if j == by else 0.0])
        start = nodes[nid(i, j)]
        end = start + outward * rng.uniform(0.35, 0.5) * size
        node_list.append(end)
        edges.append((nid(i, j), len(node_list) - 1))
        kinds.append(SPUR)
        polylines.append(np.stack([start, end]))

    kinds_arr = np.array(kinds, dtype=np.int64)
    return PathNetwork(
        nodes=np.array(node_list, dtype=np.float64),
        edges=np.array(edges, dtype=np.int64),
        polylines=tuple(np.asarray(p, dtype=np.float64) for p in polylines),
        kinds=kinds_arr,
        widths=np.array([WIDTH_M[k] for k in kinds], dtype=np.float64),
        blocks=tuple(blocks),
    )
