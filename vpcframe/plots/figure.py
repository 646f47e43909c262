"""Figure helpers shared by vpcframe's plots: Agg-only figures (no pyplot global state, safe in
worker processes and threads) and one saving convention."""

from __future__ import annotations

from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

#: Resolution of every saved PNG.
DPI = 110

#: Colours used consistently across the evaluation plots.
CORRECT = "#2ca02c"
WRONG = "#d62728"
INVALID = "#9e9e9e"
TRAIN_TRACK = "#b0c4de"


def new_figure(width_in: float, height_in: float, layout: str | None = "constrained") -> Figure:
    """A figure drawn by the Agg canvas (``savefig`` works without pyplot). ``layout=None``
    for grids of many image tiles, where the constrained layout is slow: place them with
    ``fig.subplots_adjust``."""
    return Figure(figsize=(width_in, height_in), layout=layout)


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG at ``path`` (parents created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def message(ax: Axes, text: str) -> None:
    """Replace the content of ``ax`` with a centred note (for plots with nothing to show)."""
    ax.set_axis_off()
    ax.text(0.5, 0.5, text, ha="center", va="center", fontsize=12, transform=ax.transAxes)


def map_axes(ax: Axes) -> None:
    """Set up ``ax`` as a map: east (y) to the right, north (x) up, equal metres."""
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
