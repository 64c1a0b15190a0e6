"""Pictures drawn from the VTK dumps: the assembly (the paper's Figs. 1, 4,
9), deformed particles coloured by a cell field, with the force chains
drawn between particle centres (width proportional to the normal force;
strong forces f_n >= <f_n> in red, weak in black); and a group of particles
over their undeformed shapes (Fig. 6b)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection

from deckrun.io.pvd import read_pvd
from deckrun.io.run_layout import LAST_GOOD_STEM, parse_step_file_name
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
    if not -len(entries) <= index < len(entries):
        raise PlotDataError(f"dump series '{pvd}' has {len(entries)} dumps: no index {index}")
    return entries[index], pvd.parent / entries[index].file


def _read(path):
    """Points (n, 2), flat connectivity and cell data of a dump."""
    from deckrun.io.vtk_output import read_dump

    points, conn, _, cell_data = read_dump(path)
    return points[:, :2], conn, cell_data


@figure("snapshot", paper="Figs. 1, 4, 9",
        summary="deformed particles coloured by a field, with force chains")
def snapshot(runs, field="pressure", dump=None, index=-1, chains=True, zoom=1.0):
    """The assembly at dump ``index`` (default: the last) of each run: the
    deformed meshes coloured by cell ``field`` (pressure, von_mises, J,
    rearrangement, particle_id) and, with ``chains``, one line per
    load-bearing pair, width proportional to f_n, red where f_n >= <f_n>.
    ``index`` may list several dumps (the paper's Fig. 4 at three
    compaction levels): one panel per run and dump, in a row, on one colour
    scale. ``dump``: the particle series stem in the run folder (default:
    found). ``zoom`` in (0, 1]: the central zoom x zoom of the picture's
    extent, a close-up with the element edges drawn (the paper's Fig. 1).
    A walls dump beside the particle one (``dump walls ... file X_walls``)
    adds the walls, or a periodic cell's outline, as thin black lines."""
    zoom = float(zoom)
    if not 0.0 < zoom <= 1.0:
        raise PlotDataError(f"snapshot: zoom must lie in (0, 1], got {zoom:g}")
    indices = [int(index)] if np.ndim(index) == 0 else [int(k) for k in index]
    panels = []
    for run in runs:
        pvd, contacts = _series(run, dump)
        for k in indices:
            entry, path = _entry(pvd, k)
            points, conn, fields = _read(path)
            if field not in fields:
                raise PlotDataError(f"dump '{path}': no cell field '{field}' "
                                    f"(it has: {', '.join(fields)})")
            values = np.asarray(fields[field], float)
            values = values if values.ndim == 1 else np.linalg.norm(values, axis=1)
            panels.append((run, contacts, entry, points, conn.reshape(-1, 3), values,
                           pvd.with_name(pvd.stem + "_walls.pvd")))
    # one colour range over every panel, spanning the 1st-99th percentile of
    # their elements: a few corner elements at 5x the typical stress (seen
    # at N = 500) would otherwise flatten the picture; the bar shows the clipping
    every = np.concatenate([p[5] for p in panels])
    lo, hi = np.nanpercentile(every, [1.0, 99.0]) if np.isfinite(every).any() else (0.0, 0.0)
    if hi <= lo:                            # a uniform field: matplotlib's own range
        lo = hi = None
    clipped = lo is not None and bool(np.nanmin(every) < lo or np.nanmax(every) > hi)
    close_up = zoom < 1.0
    fig, axes = new_figure(1, len(panels))
    for col, (run, contacts, entry, points, tri, values, walls) in enumerate(panels):
        ax = axes[0, col]
        art = ax.tripcolor(points[:, 0], points[:, 1], tri, facecolors=values, cmap="coolwarm",
                           alpha=0.75 if chains else 1.0, vmin=lo, vmax=hi,
                           edgecolors="#404040" if close_up else "none",
                           linewidth=0.2 if close_up else 0.0)
        if chains and contacts is not None:
            _draw_chains(ax, contacts, entry)
        if walls.exists():
            _draw_walls(ax, walls, entry)
        ax.set_aspect("equal")
        if close_up:
            lo_xy, hi_xy = points.min(axis=0), points.max(axis=0)
            centre, half = 0.5 * (lo_xy + hi_xy), 0.5 * zoom * (hi_xy - lo_xy)
            ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
            ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{run.label}: {_state_label(run, entry)}", fontsize="medium")
    unit = FIELD_UNITS.get(field, "")
    fig.colorbar(art, ax=list(axes[0]), shrink=0.7, extend="both" if clipped else "neither",
                 label=field + (f" ({unit})" if unit else "")
                 + (", 1st-99th percentile" if clipped else ""))
    fig.suptitle(f"assembly coloured by {field}" + (", force chains (red: strong)" if chains else ""),
                 fontsize="medium")
    return fig


def _draw_chains(ax, contacts, entry):
    """The force chains of the contact dump nearest in time to ``entry``."""
    path = _nearest_entry(contacts, entry)
    if path is None:
        return
    cpts, cconn, cfields = _read(path)
    if not len(cconn):
        return
    segs = cpts[cconn.reshape(-1, 2)]
    fn = np.asarray(cfields["normal_force"], float)
    strong = np.asarray(cfields["strong"]) == 1
    # widest line ~ the particle size on the page: 3 pt for a few dozen
    # pairs, thinner as sqrt(pairs) grows (N = 500)
    w_max = min(3.0, 40.0 / np.sqrt(len(fn)))
    width = w_max * (0.1 + fn / fn.max()) if fn.max() > 0 else np.full(len(fn), 0.1 * w_max)
    colors = np.where(strong[:, None], [[0.8, 0.0, 0.0, 1.0]], [[0.0, 0.0, 0.0, 1.0]])
    ax.add_collection(LineCollection(segs, linewidths=width, colors=colors))


def _nearest_entry(series, entry):
    """The path of the dump of ``series`` (.pvd) nearest in time to ``entry``,
    None when the series is empty."""
    entries = read_pvd(series)
    if not entries:
        return None
    k = int(np.argmin(np.abs(np.array([e.time for e in entries]) - entry.time)))
    return series.parent / entries[k].file


def _draw_walls(ax, walls, entry):
    """The segments of the walls dump nearest in time to ``entry`` (the box's
    walls, or a periodic cell's outline), thin black lines."""
    path = _nearest_entry(walls, entry)
    if path is None:
        return
    points, conn, _ = _read(path)
    if len(conn):
        ax.add_collection(LineCollection(points[conn.reshape(-1, 2)], linewidths=0.8,
                                         colors="black"))


def _dump_step(entry) -> int | None:
    """The step in a dump's file name (``..._NNNNNN.vtu``), None when absent."""
    name = Path(entry.file).name
    parsed = parse_step_file_name(name, Path(name).suffix)
    return parsed[1] if parsed else None


def _entry_near_phi(run, pvd, phi):
    """Index of the dump of series ``pvd`` whose phi (thermo, interpolated at
    the dump's step) is nearest ``phi``; the last dump for None."""
    entries = read_pvd(pvd)
    if not entries:
        raise PlotDataError(f"dump series '{pvd}' is empty")
    if phi is None:
        return len(entries) - 1
    steps = np.array([_dump_step(e) for e in entries], dtype=float)
    s_phi, _ = run.column("phi")
    inside = np.isfinite(steps) & (steps >= s_phi.min()) & (steps <= s_phi.max())
    if not inside.any():
        raise PlotDataError(f"run folder '{run.folder}': no dump of '{pvd.name}' lies within "
                            f"the steps of thermo's phi")
    candidates = np.flatnonzero(inside)
    phis = run.phi_at(steps[candidates])
    return int(candidates[np.argmin(np.abs(phis - phi))])


def _boundary_edges(tri):
    """Edges (m, 2) of triangles ``tri`` (k, 3) that belong to one triangle only."""
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    unique, count = np.unique(edges, axis=0, return_counts=True)
    return unique[count == 1]


def _best_rigid_fit(reference, current):
    """``reference`` (n, 2) moved by the rotation and translation that bring it
    closest to ``current`` (n, 2) in the least-squares sense (Kabsch)."""
    r0, c0 = reference.mean(axis=0), current.mean(axis=0)
    u, _, vt = np.linalg.svd((reference - r0).T @ (current - c0))
    rot = u @ vt
    if np.linalg.det(rot) < 0.0:                 # a reflection is not a motion
        u[:, -1] *= -1.0
        rot = u @ vt
    return (reference - r0) @ rot + c0


GROUP_SIZE = 7     # the particle nearest the assembly's centre and its 6 nearest neighbours


def _central_group(x, tri, pid, size=GROUP_SIZE):
    """Particle ids of the particle nearest the assembly's centre and its
    ``size - 1`` nearest neighbours (by centre distance). x (n, 2) node
    positions, tri (k, 3) triangles, pid (k,) particle id of each triangle."""
    node_pid = np.full(len(x), -1, np.int64)
    node_pid[tri.ravel()] = np.repeat(pid, 3)         # a particle's triangles own its nodes
    used = node_pid >= 0
    count = np.bincount(node_pid[used])
    ids = np.flatnonzero(count)
    centres = np.stack([np.bincount(node_pid[used], x[used, k])[ids] / count[ids]
                        for k in (0, 1)], axis=1)
    middle = centres[np.argmin(np.linalg.norm(centres - centres.mean(axis=0), axis=1))]
    return ids[np.argsort(np.linalg.norm(centres - middle, axis=1))[:size]]


def _draw_outlines(ax, x, ref, tri, pid, group):
    """Each particle of ``group``: its deformed outline (black) and its
    undeformed one ``ref`` moved by the best rigid fit (dashed grey)."""
    for i in group:
        own = tri[pid == i]
        nodes = np.unique(own)
        fitted = ref.copy()
        fitted[nodes] = _best_rigid_fit(ref[nodes], x[nodes])
        edges = _boundary_edges(own)
        ax.add_collection(LineCollection(fitted[edges], colors="0.4", linewidths=0.8,
                                         linestyles="dashed"))
        ax.add_collection(LineCollection(x[edges], colors="k", linewidths=0.8))


def _read_shapes_dump(path, field):
    """(x (n, 2), x - displacement (n, 2), triangles (k, 3), particle ids (k,),
    cell values (k,)) of a particle dump; PlotDataError naming what is missing."""
    from deckrun.io.vtk_output import read_dump

    points, conn, point_data, cells = read_dump(path)
    for name in (field, "particle_id"):
        if name not in cells:
            raise PlotDataError(f"dump '{path}': no cell field '{name}'")
    if "displacement" not in point_data:
        raise PlotDataError(f"dump '{path}': no point field 'displacement'")
    x = points[:, :2]
    ref = x - np.asarray(point_data["displacement"], float)[:, :2]
    values = np.asarray(cells[field], float)
    values = values if values.ndim == 1 else np.linalg.norm(values, axis=1)
    return x, ref, conn.reshape(-1, 3), np.asarray(cells["particle_id"]).astype(np.int64), values


#: units of the dumps' cell fields (docs/commands.md, dump particles)
FIELD_UNITS = {"pressure": "Pa", "von_mises": "Pa", "J": "-", "rearrangement": "-",
               "particle_id": "-"}


def _state_label(run, entry) -> str:
    """'step 2434, P/E = 0.301, phi = 0.978' for a dump whose step thermo
    covers (each quantity when recorded), else 't = 1.783 s'."""
    step = _dump_step(entry)
    parts = []
    if step is not None:
        for name, label, fmt in (("PE", "P/E", ".3g"), ("phi", "phi", ".3f")):
            if not run.has_column(name):
                continue
            steps, values = run.pressure_over_e() if name == "PE" else run.column(name)
            ok = np.isfinite(values)
            if ok.any() and steps[ok].min() <= step <= steps[ok].max():
                parts.append(f"{label} = {np.interp(step, steps[ok], values[ok]):{fmt}}")
    if not parts:
        return f"t = {entry.time:.4g} s"
    return f"step {step}, " + ", ".join(parts)


def _phi_label(run, entry) -> str:
    """', phi = ...' for a dump whose step thermo's phi covers, else ''."""
    step = _dump_step(entry)
    if step is None or not run.has_column("phi"):
        return ""
    try:
        return f", phi = {float(run.phi_at([step])[0]):.3f}"
    except PlotDataError:            # a dump written after the last thermo row
        return ""


@figure("shapes", paper="Fig. 6b",
        summary="a group of deformed particles over their undeformed shapes")
def shapes(runs, field="pressure", dump=None, phi=None, index=None):
    """The particle nearest the assembly's centre and its six nearest
    neighbours, at the dump whose phi is nearest ``phi`` (one value; several:
    the first; default: ``index``, else the last dump), one panel per run,
    so that pentagons and disks are compared at the same packing fraction:
    the deformed meshes coloured by cell ``field``, their outlines black, and
    dashed grey the undeformed shape of each (the dump's ``x - displacement``)
    moved by the rigid motion that fits it best to the deformed one."""
    target = phi[0] if isinstance(phi, (list, tuple, np.ndarray)) else phi
    fig, axes = new_figure(1, len(runs))
    for col, run in enumerate(runs):
        ax = axes[0, col]
        pvd, _ = _series(run, dump)
        k = int(index) if target is None and index is not None else _entry_near_phi(run, pvd, target)
        entry, path = _entry(pvd, k)
        x, ref, tri, pid, values = _read_shapes_dump(path, field)
        group = _central_group(x, tri, pid)
        picked = np.isin(pid, group)
        lo, hi = np.nanpercentile(values[picked], [1.0, 99.0])   # as in snapshot
        clip = bool(hi > lo)
        art = ax.tripcolor(x[:, 0], x[:, 1], tri[picked], facecolors=values[picked],
                           cmap="coolwarm", edgecolors="none",
                           vmin=lo if clip else None, vmax=hi if clip else None)
        fig.colorbar(art, ax=ax, shrink=0.7, extend="both" if clip else "neither",
                     label=field + (" (1-99th percentile)" if clip else ""))
        _draw_outlines(ax, x, ref, tri, pid, group)
        used = x[np.unique(tri[picked])]
        pad = 0.05 * (used.max(axis=0) - used.min(axis=0)).max()
        ax.set_xlim(used[:, 0].min() - pad, used[:, 0].max() + pad)
        ax.set_ylim(used[:, 1].min() - pad, used[:, 1].max() + pad)
        ax.set_aspect("equal")
        ax.locator_params(axis="x", nbins=4)         # mm-size close-ups: long tick labels
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{run.label}: t = {entry.time:.4g} s{_phi_label(run, entry)}",
                     fontsize="medium")
    fig.suptitle(f"deformed particles coloured by {field} (dashed: undeformed shape, "
                 f"best rigid fit)", fontsize="medium")
    return fig
