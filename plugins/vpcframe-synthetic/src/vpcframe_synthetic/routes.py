"""Routes of the robot on the path network.

A route is a walk on the network's graph: a list of :class:`Step`. The training route favours
paths it has not driven yet but keeps revisiting (loops), and now and then drives part of a
path and turns back (out-and-back segments, also forced at dead ends). The test route prefers
the paths the training route drove *in the same direction*, but also takes some in the
opposite direction and some the training route never drove: the two routes overlap only
partly, as NCLT's sessions do.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from vpcframe_synthetic.network import PathNetwork, resample_polyline


@dataclass(frozen=True)
class Step:
    """Drive ``edge`` from node ``start`` towards node ``toward``. With ``fraction < 1`` the
    robot drives only that share of the edge, turns around and comes back to ``start``."""

    edge: int
    start: int
    toward: int
    fraction: float = 1.0

    @property
    def end(self) -> int:
        """The node the step ends at."""
        return self.toward if self.fraction >= 1.0 else self.start


@dataclass
class WalkState:
    """What a walk has done so far: its steps and how often it drove each edge."""

    steps: list[Step] = field(default_factory=list)
    visits: dict[int, int] = field(default_factory=dict)

    def add(self, st: Step) -> None:
        self.steps.append(st)
        self.visits[st.edge] = self.visits.get(st.edge, 0) + 1

    def recent(self, edge: int, n: int = 4) -> bool:
        return any(s.edge == edge for s in self.steps[-n:])


#: ``weight(edge, from_node, to_node, state) -> float > 0``.
Weight = Callable[[int, int, int, WalkState], float]


def centre_line(network: PathNetwork, steps: list[Step]) -> tuple[np.ndarray, list[int]]:
    """The route's centre-line polyline ``(P, 2)`` (no repeated points) and the indices of
    its U-turn vertices (where the direction reverses)."""
    pts: list[np.ndarray] = [network.nodes[steps[0].start][None]]
    for st in steps:
        line = network.directed_polyline(st.edge, st.start)
        if st.fraction < 1.0:
            dense = resample_polyline(line, 0.5)
            cut = dense[: max(2, int(round(st.fraction * (len(dense) - 1))) + 1)]
            pts.append(cut[1:])
            pts.append(cut[::-1][1:])
        else:
            pts.append(line[1:])
    line = np.concatenate(pts)
    step = np.linalg.norm(np.diff(line, axis=0), axis=1)
    line = line[np.concatenate([[True], step > 1e-9])]
    d = np.diff(line, axis=0)
    d /= np.linalg.norm(d, axis=1)[:, None]
    cosines = np.einsum("ij,ij->i", d[:-1], d[1:])
    uturns = [int(i) + 1 for i in np.nonzero(cosines < -0.95)[0]]
    return line, uturns


def step_length(network: PathNetwork, st: Step) -> float:
    """Metres driven by one step."""
    L = float(network.lengths[st.edge])
    return 2 * st.fraction * L if st.fraction < 1.0 else L


def plan_walk(network: PathNetwork, start: int, length_m: float, weight: Weight,
              rng: np.random.Generator, out_and_back: float = 0.0) -> list[Step]:
    """A random walk from node ``start`` of at least ``length_m`` metres.

    At each node the next edge is drawn with probability proportional to ``weight``; turning
    straight back along the edge just driven is avoided unless the node is a dead end. With
    probability ``out_and_back`` a step drives only 30–70 % of its edge and comes back.
    """
    incident = network.incident()
    state = WalkState()
    node, prev_edge, total = start, -1, 0.0
    while total < length_m:
        options = incident[node]
        w = np.array([weight(e, node, other, state) for e, other in options], dtype=np.float64)
        if len(options) > 1:
            w = np.where([e == prev_edge for e, _ in options], w * 0.02, w)
        w = np.maximum(w, 1e-9)
        e, other = options[int(rng.choice(len(options), p=w / w.sum()))]
        if out_and_back > 0 and len(options) > 1 and rng.random() < out_and_back:
            st = Step(e, node, other, float(rng.uniform(0.3, 0.7)))
        else:
            st = Step(e, node, other)
        state.add(st)
        total += step_length(network, st)
        node, prev_edge = st.end, e
    return state.steps


def directed_usage(steps: list[Step]) -> dict[tuple[int, int], float]:
    """Share of each directed edge ``(edge, from_node)`` the steps drive, summed over steps
    (an out-and-back step counts its fraction in both directions)."""
    use: dict[tuple[int, int], float] = {}
    for st in steps:
        use[(st.edge, st.start)] = use.get((st.edge, st.start), 0.0) + st.fraction
        if st.fraction < 1.0:
            use[(st.edge, st.toward)] = use.get((st.edge, st.toward), 0.0) + st.fraction
    return use


def train_route(network: PathNetwork, length_m: float, rng: np.random.Generator) -> list[Step]:
    """The mapping route from the campus's south-west corner: prefers undriven paths, so it
    covers much of the campus, and revisits places through loops and out-and-back segments."""

    def weight(e: int, a: int, b: int, state: WalkState) -> float:
        w = 8.0 if state.visits.get(e, 0) == 0 else 1.0
        return w * (0.3 if state.recent(e) else 1.0)

    start = int(np.argmin(network.nodes[:, 0] + network.nodes[:, 1]))
    return plan_walk(network, start, length_m, weight, rng, out_and_back=0.07)


def driven_prefix(network: PathNetwork, steps: list[Step], length_m: float) -> list[Step]:
    """The steps a route has (at least partly) driven after ``length_m`` metres."""
    out, total = [], 0.0
    for st in steps:
        if total >= length_m:
            break
        out.append(st)
        total += step_length(network, st)
    return out


def candidate_test_route(network: PathNetwork, train: list[Step], length_m: float,
                         rng: np.random.Generator) -> list[Step]:
    """One candidate test route, from a random junction of the training route: it prefers the
    paths the training route drove in the same direction, takes some of them backwards and
    some it never drove, and avoids repeating itself."""
    use = directed_usage(train)
    degree = np.array([len(x) for x in network.incident()])

    def weight(e: int, a: int, b: int, state: WalkState) -> float:
        if use.get((e, a), 0.0) > 0:
            w = 6.0
        elif use.get((e, b), 0.0) > 0:
            w = 1.2
        else:
            w = 0.15
        return w * (0.35 if state.visits.get(e, 0) else 1.0)

    visited = {st.start for st in train}
    starts = [n for n in np.nonzero(degree >= 3)[0] if n in visited] or list(visited)
    start = int(rng.choice(starts))
    return plan_walk(network, start, length_m, weight, rng, out_and_back=0.08)
