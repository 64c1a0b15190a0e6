"""The snapshot figure (paper Figs. 1, 4, 9) drawn from VTK dump series."""

import numpy as np
import pytest

from deckrun.io.pvd import PvdSeries
from deckrun.io.vtk_output import write_contacts_vtp, write_particles_vtu
from deckrun.plots import plot_figure
from deckrun.plots.run_data import PlotDataError


def _dumps(folder):
    pts = np.array([[0, 0], [1, 0], [0, 1], [2, 0], [3, 0], [2, 1]], float)
    cells = np.array([[0, 1, 2], [3, 4, 5]])
    out = folder / "out"
    out.mkdir()
    particles, contacts = PvdSeries(out / "p.pvd"), PvdSeries(out / "p_contacts.pvd")
    for step, t in ((0, 0.0), (10, 0.5)):
        f = write_particles_vtu(out / f"p_{step:06d}.vtu", pts, cells, "T3",
                                {"displacement": np.zeros((6, 2))},
                                {"pressure": np.array([1.0, 2.0 + t]), "particle_id": np.array([0, 1])})
        particles.add(t, f)
        g = write_contacts_vtp(out / f"p_contacts_{step:06d}.vtp", np.array([[0.3, 0.3]]),
                               np.array([[2.3, 0.3]]),
                               cell_data={"normal_force": np.array([1.0]), "strong": np.array([1])})
        contacts.add(t, g)


def test_snapshot_draws_particles_and_chains(tmp_path):
    _dumps(tmp_path)
    fig = plot_figure("snapshot", [tmp_path], tmp_path / "snap.png")
    ax = fig.axes[0]
    assert (tmp_path / "snap.png").stat().st_size > 5000
    assert len(ax.collections) == 2                   # the meshes and the force chains
    assert "t = 0.5" in ax.get_title()                # the last dump by default
    fig = plot_figure("snapshot", [tmp_path], tmp_path / "first.png", index=0, chains=False)
    assert "t = 0 s" in fig.axes[0].get_title() and len(fig.axes[0].collections) == 1


def test_snapshot_of_several_dumps_shares_one_colour_scale(tmp_path):
    _dumps(tmp_path)          # pressure (1, 2) at t = 0, (1, 2.5) at t = 0.5
    fig = plot_figure("snapshot", [tmp_path], tmp_path / "both.png", index=[0, -1],
                      chains=False)
    meshes = [ax.collections[0] for ax in fig.axes[:2]]
    assert "t = 0 s" in fig.axes[0].get_title() and "t = 0.5" in fig.axes[1].get_title()
    # the range of both panels together (1st-99th percentile of 1, 2, 1, 2.5)
    lo, hi = np.percentile([1.0, 2.0, 1.0, 2.5], [1.0, 99.0])
    for mesh in meshes:
        assert mesh.get_clim() == pytest.approx((lo, hi))
    assert len(fig.axes) == 3                          # two panels, one colour bar
    with pytest.raises(PlotDataError, match="has 2 dumps: no index 2"):
        plot_figure("snapshot", [tmp_path], tmp_path / "three.png", index=[0, 1, 2])


def test_snapshot_names_a_missing_field(tmp_path):
    _dumps(tmp_path)
    with pytest.raises(PlotDataError, match="no cell field 'J'"):
        plot_figure("snapshot", [tmp_path], tmp_path / "x.png", field="J")


def _rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def test_best_rigid_fit_recovers_a_rigid_motion_and_never_mirrors():
    from deckrun.plots.snapshot import _best_rigid_fit

    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    moved = square @ _rotation(0.7).T + [3.0, -2.0]
    assert np.allclose(_best_rigid_fit(square, moved), moved, atol=1e-12)
    mirrored = square * [-1.0, 1.0]                   # not reachable by a motion
    fitted = _best_rigid_fit(square, mirrored)
    assert np.isclose(np.linalg.det(np.stack([fitted[1] - fitted[0], fitted[3] - fitted[0]])), 1.0)


def test_boundary_edges_of_a_meshed_square():
    from deckrun.plots.snapshot import _boundary_edges

    edges = _boundary_edges(np.array([[0, 1, 2], [0, 2, 3]]))
    assert sorted(map(tuple, edges)) == [(0, 1), (0, 3), (1, 2), (2, 3)]   # not the diagonal


def test_shapes_draws_the_dump_nearest_phi_with_the_fitted_undeformed_outlines(tmp_path):
    # one square particle (two triangles) rotated rigidly by 0.3 rad at step
    # 10 and squashed at step 20: the fitted undeformed outline matches the
    # deformed one at step 10 and not at step 20
    ref = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    cells = np.array([[0, 1, 2], [0, 2, 3]])
    out = tmp_path / "out"
    out.mkdir()
    series = PvdSeries(out / "p.pvd")
    shapes = {10: ref @ _rotation(0.3).T + 5.0, 20: ref * [1.2, 0.7]}
    for step, x in shapes.items():
        f = write_particles_vtu(out / f"p_{step:06d}.vtu", x, cells, "T3",
                                {"displacement": x - ref},
                                {"pressure": np.array([1.0, 2.0]), "particle_id": np.array([0, 0])})
        series.add(0.1 * step, f)
    (tmp_path / "thermo.csv").write_text("step,phi,PE\n0,0.80,0\n10,0.82,1e-3\n20,0.90,1e-2\n")
    fig = plot_figure("shapes", [tmp_path], tmp_path / "shapes.png", phi=[0.83], dump="out/p")
    ax = fig.axes[0]
    assert "phi = 0.820" in ax.get_title()            # the dump of step 10, not the last
    dashed, solid = (c.get_segments() for c in ax.collections[1:3])
    assert np.allclose(np.sort(np.concatenate(dashed), axis=0),
                       np.sort(np.concatenate(solid), axis=0), atol=1e-9)
    fig = plot_figure("shapes", [tmp_path], tmp_path / "last.png", dump="out/p")
    assert "phi = 0.900" in fig.axes[0].get_title()
    dashed, solid = (c.get_segments() for c in fig.axes[0].collections[1:3])
    assert not np.allclose(np.sort(np.concatenate(dashed), axis=0),
                           np.sort(np.concatenate(solid), axis=0), atol=1e-3)


def test_a_walls_dump_beside_the_particles_draws_the_walls(tmp_path):
    # a periodic cell's walls dump holds its outline: four segments
    from deckrun.io.vtk_output import write_walls_vtp
    _dumps(tmp_path)
    out = tmp_path / "out"
    walls = PvdSeries(out / "p_walls.pvd")
    corners = np.array([[-1.0, -1.0], [4.0, -1.0], [4.0, 2.0], [-1.0, 2.0]])
    outline = np.array([[corners[k], corners[(k + 1) % 4]] for k in range(4)])
    for step, t in ((0, 0.0), (10, 0.5)):
        walls.add(t, write_walls_vtp(out / f"p_walls_{step:06d}.vtp", outline,
                                     cell_data={"normal_force": np.zeros(4), "wall": np.arange(4)},
                                     time=t))
    fig = plot_figure("snapshot", [tmp_path], tmp_path / "walls.png", chains=False)
    ax = fig.axes[0]
    assert len(ax.collections) == 2                   # the meshes and the outline
    segments = np.array(ax.collections[1].get_segments())
    assert segments.shape == (4, 2, 2) and np.allclose(segments, outline)
