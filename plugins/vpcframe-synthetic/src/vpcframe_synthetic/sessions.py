"""Sessions of the synthetic campus: one drive each, with its route, timing and clocks.

A session is planned (routes, trajectory, timestamps, ground-truth rows) without rendering;
:mod:`vpcframe_synthetic.generate` then renders and writes it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vpcframe_synthetic import routes
from vpcframe_synthetic.coverage import Overlap, pose_overlap
from vpcframe_synthetic.session_spec import SessionSpec, start_utime
from vpcframe_synthetic.trajectory import DriveStyle, Trajectory, make_trajectory
from vpcframe_synthetic.world import World

#: How each role drives (the test robot is a little faster and keeps further right).
STYLES = {
    "train": DriveStyle(cruise_mps=1.25, lane_m=0.7, stop_every_m=90.0),
    "test": DriveStyle(cruise_mps=1.35, lane_m=1.0, stop_every_m=130.0),
}
#: Leading ground-truth rows written as NaN (NCLT's files start like that).
NAN_ROWS = 12


@dataclass(frozen=True)
class SessionPlan:
    """A planned session.

    Attributes:
        spec: what was asked.
        steps: the route on the network.
        trajectory: the timed path.
        gt_rows: ``(R, 7)`` float64 ground truth ``utime, x, y, z, roll, pitch, yaw`` at
            ``gt_hz``, the first :data:`NAN_ROWS` rows NaN but for utime.
        image_utime: ``(N,)`` int64 image timestamps (µs), inside the valid ground truth.
        image_xy: ``(N, 2)``, image_yaw ``(N,)``: the exact pose of each image.
        overlap: for a test session, how its route overlaps the training route.
    """

    spec: SessionSpec
    steps: list[routes.Step]
    trajectory: Trajectory
    gt_rows: np.ndarray
    image_utime: np.ndarray
    image_xy: np.ndarray
    image_yaw: np.ndarray
    overlap: Overlap | None


def _style(world: World, role: str) -> DriveStyle:
    """How ``role`` drives ``world``: :data:`STYLES` with the preset's speed variation."""
    return dataclasses.replace(STYLES[role], speed_variation=world.preset.speed_variation)


def _timed(world: World, steps: list[routes.Step], style: DriveStyle,
           rng_seed: list[int]) -> Trajectory:
    line, uturns = routes.centre_line(world.network, steps)
    return make_trajectory(line, uturns, style, np.random.default_rng(rng_seed))


def _image_times(spec: SessionSpec, camera_hz: float, gt_hz: float,
                 rng: np.random.Generator) -> np.ndarray:
    """Image times (s) from the session start: after the NaN rows, ~``camera_hz`` with jitter."""
    first = (NAN_ROWS + 1) / gt_hz + 0.3
    return first + np.arange(spec.n_images) / camera_hz + rng.uniform(-2e-3, 2e-3, spec.n_images)


def _groundtruth(spec: SessionSpec, traj: Trajectory, end_s: float, gt_hz: float,
                 rng: np.random.Generator) -> np.ndarray:
    """Ground-truth rows from the start to ``end_s`` at ``gt_hz``; the first NaN."""
    t_gt = np.arange(int(math.floor(min(end_s, traj.duration) * gt_hz)) + 1) / gt_hz
    xy, yaw = traj.at(t_gt)
    z = 0.002 * xy[:, 0] - 0.0015 * xy[:, 1] + 0.02 * np.sin(t_gt / 7.0)
    roll = 0.01 * np.sin(t_gt / 3.1 + rng.uniform(0, 6))
    pitch = 0.01 * np.sin(t_gt / 4.3 + rng.uniform(0, 6))
    utime = start_utime(spec.date) + np.round(t_gt * 1e6)
    rows = np.column_stack([utime, xy, z, roll, pitch, yaw])
    rows[:NAN_ROWS, 1:] = np.nan
    return rows


def _drive(world: World, spec: SessionSpec, make_steps, style: DriveStyle, t_img: np.ndarray,
           seed: list[int]) -> tuple[list[routes.Step], Trajectory]:
    """A route (from ``make_steps(length, rng)``) long enough to last until the last image."""
    need_s = float(t_img[-1]) + 1.5
    length = need_s * style.cruise_mps * 1.1
    for attempt in range(8):
        steps = make_steps(length, np.random.default_rng(seed + [attempt]))
        traj = _timed(world, steps, style, seed + [100 + attempt])
        if traj.duration >= need_s:
            return steps, traj
        length *= 1.2 * need_s / max(traj.duration, 1.0)
    raise RuntimeError(f"could not plan a route long enough for session {spec.date}")


def _score(ov: Overlap, invalid_range: tuple[float, float], min_opposite: float) -> float:
    """0 when ``ov`` is acceptable, else how far it is from it."""
    lo, hi = invalid_range
    return max(0.0, lo - ov.invalid) + max(0.0, ov.invalid - hi) + \
        3.0 * max(0.0, min_opposite - ov.opposite)


def _plan_test(world: World, spec: SessionSpec, train: SessionPlan, t_img: np.ndarray,
               seed: list[int], attempts: int, invalid_range: tuple[float, float],
               min_opposite: float):
    """The best of up to ``attempts`` candidate test routes (see :func:`plan_sessions`)."""
    t_last = (train.image_utime[-1] - start_utime(train.spec.date)) / 1e6
    s_last = float(np.interp(t_last, train.trajectory.time_knots, train.trajectory.s_knots))
    driven = routes.driven_prefix(world.network, train.steps, s_last)
    best = None
    for attempt in range(attempts):
        steps, traj = _drive(
            world, spec, lambda L, r: routes.candidate_test_route(world.network, driven, L, r),
            _style(world, spec.role), t_img, seed + [1000 + attempt])
        xy, yaw = traj.at(t_img)
        ov = pose_overlap(train.image_xy, train.image_yaw, xy, yaw)
        score = _score(ov, invalid_range, min_opposite)
        if best is None or score < best[0]:
            best = (score, steps, traj, xy, yaw, ov)
        if score == 0.0:
            break
    assert best is not None
    return best[1:]


def plan_sessions(world: World, specs: list[SessionSpec], camera_hz: float, gt_hz: float,
                  seed: int, test_attempts: int = 30,
                  invalid_range: tuple[float, float] = (0.05, 0.16),
                  min_opposite: float = 0.03) -> list[SessionPlan]:
    """Plan every session (deterministic for ``seed``).

    There must be exactly one ``train`` session. Each ``test`` session draws up to
    ``test_attempts`` routes (:func:`routes.candidate_test_route`) and keeps the first whose
    images are invalid under the ground-truth rule for a share inside ``invalid_range`` and
    drive against the training direction for at least ``min_opposite`` (else the closest).
    """
    trains = [i for i, s in enumerate(specs) if s.role == "train"]
    if len(trains) != 1:
        raise ValueError(f"exactly one session must have role 'train', got {len(trains)}")
    plans: dict[int, SessionPlan] = {}
    for i in trains + [i for i in range(len(specs)) if i not in trains]:
        spec = specs[i]
        t_img = _image_times(spec, camera_hz, gt_hz, np.random.default_rng([seed, 30 + i]))
        ov = None
        if spec.role == "train":
            steps, traj = _drive(
                world, spec,
                lambda L, r: routes.train_route(world.network, L, r,
                                                world.preset.opposite_revisits),
                _style(world, "train"), t_img, [seed, 10 + i])
            xy, yaw = traj.at(t_img)
        else:
            steps, traj, xy, yaw, ov = _plan_test(world, spec, plans[trains[0]], t_img,
                                                  [seed, 10 + i], test_attempts, invalid_range,
                                                  min_opposite)
        rows = _groundtruth(spec, traj, float(t_img[-1]) + 1.0, gt_hz,
                            np.random.default_rng([seed, 40 + i]))
        utime = start_utime(spec.date) + np.round(t_img * 1e6).astype(np.int64)
        plans[i] = SessionPlan(spec, steps, traj, rows, utime, xy, yaw, ov)
    return [plans[i] for i in range(len(specs))]
