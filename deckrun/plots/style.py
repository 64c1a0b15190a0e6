"""Figure layout, colours and PNG output shared by every figure.

Figures are built on ``matplotlib.figure.Figure`` with an Agg canvas (no
pyplot, no global state, no display needed). A run keeps one colour in
every panel (its index in the list of runs, tab10 cycle). Where the paper
shows pentagons in the main panel and disks in an inset, runs are grouped
by shape and each group gets its own panel, polygons first.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from deckrun.io.atomic import atomic_path

PANEL_SIZE = (4.6, 3.6)   # inches per panel
DPI = 150
MARKER = dict(marker="o", markersize=3.0, linestyle="none")
LINESTYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1)), (0, (1, 3)))
PHI_COLORMAP = "viridis"


def new_figure(n_rows: int, n_cols: int):
    """A Figure with an (n_rows, n_cols) grid of axes (always a 2D ndarray)."""
    fig = Figure(figsize=(PANEL_SIZE[0] * n_cols, PANEL_SIZE[1] * n_rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, squeeze=False)
    return fig, axes


def run_color(index: int):
    """The colour of run number ``index`` (tab10 cycle)."""
    return colormaps["tab10"](index % 10)


def linestyle(index: int):
    """Line style number ``index`` (cycled), to tell runs apart when colour encodes phi or c."""
    return LINESTYLES[index % len(LINESTYLES)]


def group_by_shape(runs):
    """[(title, [(global_index, run), ...]), ...]: one group per particle shape.

    Polygons come first (most sides first), then disks, then runs of unknown
    shape; runs keep their order inside a group.
    """
    groups: dict = {}
    for k, run in enumerate(runs):
        groups.setdefault(run.n_sides, []).append((k, run))

    def order(n):
        return (2, 0) if n is None else (1, 0) if n == 0 else (0, -n)
    return [(runs[members[0][0]].shape_name, members)
            for n, members in sorted(groups.items(), key=lambda item: order(item[0]))]


def phi_norm(values) -> Normalize:
    """Colour normalisation over the packing fractions of the curves drawn."""
    values = np.asarray(values, dtype=float)
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    if hi <= lo:
        hi = lo + 1e-6
    return Normalize(lo, hi)


def phi_colorbar(fig, axes, norm: Normalize):
    """A colourbar for phi beside ``axes`` (adds one axes to the figure)."""
    from matplotlib.cm import ScalarMappable
    mappable = ScalarMappable(norm=norm, cmap=PHI_COLORMAP)
    return fig.colorbar(mappable, ax=list(np.ravel(axes)), label=r"$\phi$", shrink=0.9)


def phi_color(norm: Normalize, phi: float):
    return colormaps[PHI_COLORMAP](norm(phi))


def proxy(label: str, color="k", ls="-", marker=None) -> Line2D:
    """A legend handle not drawn in any axes."""
    return Line2D([], [], color=color, linestyle=ls, marker=marker, markersize=4, label=label)


def legend(ax, handles=None, **kwargs):
    kwargs.setdefault("fontsize", "small")
    kwargs.setdefault("frameon", False)
    if handles is None:
        return ax.legend(**kwargs)
    return ax.legend(handles=handles, **kwargs)


def note(ax, text: str):
    """A centred message in an empty panel (data the panel needs is not there)."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center",
            fontsize="small", wrap=True)


def positive(*arrays):
    """The arrays restricted to samples where every one is finite and > 0 (for log axes)."""
    arrays = [np.asarray(a, dtype=float) for a in arrays]
    keep = np.ones(arrays[0].shape, dtype=bool)
    for a in arrays:
        keep &= np.isfinite(a) & (a > 0)
    return [a[keep] for a in arrays]


def finite(*arrays):
    """The arrays restricted to samples where every one is finite."""
    arrays = [np.asarray(a, dtype=float) for a in arrays]
    keep = np.ones(arrays[0].shape, dtype=bool)
    for a in arrays:
        keep &= np.isfinite(a)
    return [a[keep] for a in arrays]


def first_crossing(x, y, level: float) -> float:
    """y where x first reaches ``level`` (linear between the two samples
    around it; x in recorded order), NaN when it never does. x, y:
    ndarray(shape=[n])."""
    x, y = finite(np.asarray(x, float), np.asarray(y, float))
    hit = np.flatnonzero(x >= level)
    if hit.size == 0:
        return math.nan
    k = int(hit[0])
    if k == 0:
        return float(y[0]) if x[0] == level else math.nan
    x0, x1, y0, y1 = x[k - 1], x[k], y[k - 1], y[k]
    return float(y0 + (y1 - y0) * (level - x0) / (x1 - x0)) if x1 > x0 else float(y1)


def save_png(fig, path, dpi: int = DPI) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temp file, then rename)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return path
