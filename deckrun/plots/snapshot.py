"""Snapshots of the assembly from the VTK dumps (the paper's Figs. 1, 4, 9):
deformed particles coloured by a cell field, with the force chains drawn
between particle centres (width proportional to the normal force; strong
forces f_n >= <f_n> in red, weak in black)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection

from deckrun.io.pvd import read_pvd
from deckrun.io.run_layout import LAST_GOOD_STEM
from deckrun.plots.registry import figure
from deckrun.plots.run_data import PlotDataError
from deckrun.plots.style import new_figure


def _series(run, dump):
    """(particles .pvd, contacts .pvd or None) of a run: ``dump`` is the
    particle dump's stem relative to the run folder (e.g. ``out/pentagons``);
    None picks the only particle series found."""
    folder = Path(run.folder)
    if dump is not None:
        pvd = folder / f"{dump}.pvd"
        if not pvd.exists():
            raise PlotDataError(f"run folder '{folder}': no dump series '{dump}.pvd'")
    else:
        found = [p for p in sorted(folder.rglob("*.pvd"))
                 if not p.stem.endswith("_contacts") and p.stem != LAST_GOOD_STEM
                 and p.with_name(p.stem + "_contacts.pvd").exists()]
        if not found:
            raise PlotDataError(f"run folder '{folder}': no particle dump with a contacts "
                                f"dump beside it (dump particles ... file X and dump contacts "
                                f"... file X_contacts)")
        pvd = found[0]
    contacts = pvd.with_name(pvd.stem + "_contacts.pvd")
    return pvd, contacts if contacts.exists() else None


def _entry(pvd, index):
    entries = read_pvd(pvd)
    if not entries:
        raise PlotDataError(f"dump series '{pvd}' is empty")
    return entries[index], pvd.parent / entries[index].file


def _read(path):
    """Points (n, 2), flat connectivity and cell data of a dump."""
    from deckrun.io.vtk_output import read_dump

    points, conn, _, cell_data = read_dump(path)
    return points[:, :2], conn, cell_data


@figure("snapshot", paper="Figs. 1, 4, 9",
        summary="deformed particles coloured by a field, with force chains")
def snapshot(runs, field="pressure", dump=None, index=-1, chains=True):
    """The assembly at dump ``index`` (default: the last) of each run: the
    deformed meshes coloured by cell ``field`` (pressure, von_mises, J,
    rearrangement, particle_id) and, with ``chains``, one line per
    load-bearing pair, width proportional to f_n, red where f_n >= <f_n>.
    ``dump``: the particle series stem in the run folder (default: found)."""
    fig, axes = new_figure(1, len(runs))
    for col, run in enumerate(runs):
        ax = axes[0, col]
        pvd, contacts = _series(run, dump)
        entry, path = _entry(pvd, int(index))
        points, conn, fields = _read(path)
        if field not in fields:
            raise PlotDataError(f"dump '{path}': no cell field '{field}' (it has: {', '.join(fields)})")
        tri = conn.reshape(-1, 3)
        values = np.asarray(fields[field], float)
        values = values if values.ndim == 1 else np.linalg.norm(values, axis=1)
        # the colour range spans the 1st-99th percentile of the elements: a
        # few corner elements at 5x the typical stress (seen at N = 500)
        # would otherwise flatten the picture; the bar shows the clipping
        lo, hi = np.nanpercentile(values, [1.0, 99.0]) if np.isfinite(values).any() else (0.0, 0.0)
        if hi <= lo:                        # a uniform field: matplotlib's own range
            lo = hi = None
        clipped = lo is not None and bool(np.nanmin(values) < lo or np.nanmax(values) > hi)
        art = ax.tripcolor(points[:, 0], points[:, 1], tri, facecolors=values, cmap="coolwarm",
                           alpha=0.75 if chains else 1.0, edgecolors="none", vmin=lo, vmax=hi)
        fig.colorbar(art, ax=ax, shrink=0.7, extend="both" if clipped else "neither",
                     label=field + (" (1-99th percentile)" if clipped else ""))
        if chains and contacts is not None:
            times = [e.time for e in read_pvd(contacts)]
            k = int(np.argmin(np.abs(np.array(times) - entry.time)))
            cpath = contacts.parent / read_pvd(contacts)[k].file
            cpts, cconn, cfields = _read(cpath)
            if len(cconn):
                segs = cpts[cconn.reshape(-1, 2)]
                fn = np.asarray(cfields["normal_force"], float)
                strong = np.asarray(cfields["strong"]) == 1
                # widest line ~ the particle size on the page: 3 pt for a
                # few dozen pairs, thinner as sqrt(pairs) grows (N = 500)
                w_max = min(3.0, 40.0 / np.sqrt(len(fn)))
                width = w_max * (0.1 + fn / fn.max()) if fn.max() > 0 else np.full(len(fn), 0.1 * w_max)
                colors = np.where(strong[:, None], [[0.8, 0.0, 0.0, 1.0]], [[0.0, 0.0, 0.0, 1.0]])
                ax.add_collection(LineCollection(segs, linewidths=width, colors=colors))
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{run.label}: t = {entry.time:.4g} s", fontsize="medium")
    fig.suptitle(f"assembly coloured by {field}" + (", force chains (red: strong)" if chains else ""),
                 fontsize="medium")
    return fig
