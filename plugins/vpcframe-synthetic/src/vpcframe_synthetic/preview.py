"""The picture of a generated campus: the map with every session's trajectory, and a strip of
sample images of each session at the same places (so the weathers can be compared)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vpcframe.api import heading_difference_deg
from vpcframe_synthetic.sessions import SessionPlan
from vpcframe_synthetic.world import World

_ROUTE_COLOURS = ("#1f5fd0", "#e8730c", "#2a9d3a", "#9b2fae")
N_SAMPLES = 6


def sample_places(plans: list[SessionPlan], n: int = N_SAMPLES) -> list[list[int]]:
    """For ``n`` places spread along the first session's route, the image index of each
    session nearest that place with a heading within 30° (or the nearest at all)."""
    first = plans[0]
    travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(first.image_xy, axis=0),
                                                                axis=1))])
    targets = np.searchsorted(travelled, travelled[-1] * (np.arange(n) + 0.5) / n)
    targets = np.minimum(targets, len(first.image_xy) - 1)
    out = []
    for k in targets:
        p, h = first.image_xy[k], first.image_yaw[k]
        row = [int(k)]
        for plan in plans[1:]:
            dist = np.linalg.norm(plan.image_xy - p, axis=1)
            aligned = heading_difference_deg(plan.image_yaw, h) <= 30.0
            dist_pen = np.where(aligned, dist, dist + 1e3)
            row.append(int(np.argmin(dist_pen)))
        out.append(row)
    return out


def write_map_picture(world: World, plans: list[SessionPlan], images: list[list[np.ndarray]],
                      places: list[list[int]], path: Path) -> Path:
    """Draw the campus map, the trajectories and ``images[place][session]`` to ``path`` (PNG).

    ``places`` is :func:`sample_places`' result, ``images`` the rendered images at those
    indices (upright ``(H, W, 3)`` uint8).
    """
    from matplotlib.collections import EllipseCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    n_sess = len(plans)
    n = len(places)
    fig_w, fig_h = 6.5 + 1.6 * n, max(6.0, 1.9 * n_sess + 1.0)
    fig = Figure(figsize=(fig_w, fig_h), dpi=110)
    ax = fig.add_axes((0.03, 0.06, 0.42, 0.88))
    # Ground materials as a faint background (rows are x/north, columns y/east).
    g = world.grid
    extent = (g.origin[1], g.origin[1] + g.shape[1] * g.res,
              g.origin[0], g.origin[0] + g.shape[0] * g.res)
    palette = np.array([(0.80, 0.90, 0.75), (0.85, 0.85, 0.83), (0.62, 0.62, 0.64),
                        (0.88, 0.84, 0.78), (0.95, 0.95, 0.95), (0.9, 0.8, 0.3), (0.7, 0.6, 0.5)])
    ax.imshow(palette[world.ground[::2, ::2]], origin="lower", extent=extent,
              interpolation="nearest")
    f = world.facades
    for poly, colour, name in zip(world.buildings.polygons, f.base, f.names):
        ax.add_patch(Polygon(poly[:, ::-1], closed=True, facecolor=colour, edgecolor="k", lw=0.6))
        c = poly.mean(axis=0)
        ax.text(c[1], c[0], name, fontsize=5, ha="center", va="center", color="k",
                bbox=dict(boxstyle="round,pad=0.1", fc="white", alpha=0.6, lw=0))
    t = world.trees
    ax.add_collection(EllipseCollection(
        2 * t.crown_r, 2 * t.crown_r, np.zeros(len(t)), units="xy", offsets=t.xy[:, ::-1],
        offset_transform=ax.transData, facecolors=np.where(t.conifer, "#1d5030", "#4a9a40"),
        alpha=0.6, lw=0))
    ax.scatter(world.poles.xy[:, 1], world.poles.xy[:, 0], s=2, c="k")
    for k, plan in enumerate(plans):
        colour = _ROUTE_COLOURS[k % len(_ROUTE_COLOURS)]
        xy = plan.image_xy
        label = f"{plan.spec.role} {plan.spec.date} ({plan.spec.weather}, {len(xy)} images)"
        ax.plot(xy[:, 1], xy[:, 0], "-", color=colour, lw=1.2, alpha=0.85, label=label)
        step = max(1, len(xy) // 40)
        ax.quiver(xy[::step, 1], xy[::step, 0], np.sin(plan.image_yaw[::step]),
                  np.cos(plan.image_yaw[::step]), color=colour, scale=40, width=0.004, alpha=0.9)
        ax.plot(xy[0, 1], xy[0, 0], "o", color=colour, ms=6, mec="k")
    for j, row in enumerate(places):
        p = plans[0].image_xy[row[0]]
        ax.annotate(str(j + 1), (p[1], p[0]), fontsize=8, weight="bold", color="white",
                    ha="center", va="center",
                    bbox=dict(boxstyle="circle,pad=0.2", fc="#c0102a", lw=0))
    lo, hi = world.campus_lo - 45, world.campus_hi + 45
    ax.set_xlim(lo[1], hi[1])
    ax.set_ylim(lo[0], hi[0])
    ax.set_aspect("equal")
    ax.set_xlabel("y (m, east)")
    ax.set_ylabel("x (m, north)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), fontsize=7, ncol=1, frameon=False)
    ax.set_title(f"synthetic campus '{world.preset.name}' (seed {world.seed}): "
                 f"{len(world.buildings)} buildings, {len(world.trees)} trees", fontsize=9)
    # The strip: one column per place, one row per session.
    left, width = 0.48, 0.5
    cell_w = width / n
    aspect = images[0][0].shape[0] / images[0][0].shape[1]
    cell_h = cell_w * fig_w / fig_h * aspect
    bottom = 0.5 - 0.5 * n_sess * cell_h
    for j in range(n):
        for k in range(n_sess):
            a = fig.add_axes((left + j * cell_w, bottom + (n_sess - 1 - k) * cell_h,
                              cell_w * 0.96, cell_h * 0.96))
            a.imshow(images[j][k], interpolation="nearest")
            a.set_xticks([])
            a.set_yticks([])
            if k == 0:
                a.set_title(f"place {j + 1}", fontsize=8)
            if j == 0:
                a.set_ylabel(f"{plans[k].spec.date}\n{plans[k].spec.weather}", fontsize=7)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
