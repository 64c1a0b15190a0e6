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


def test_snapshot_names_a_missing_field(tmp_path):
    _dumps(tmp_path)
    with pytest.raises(PlotDataError, match="no cell field 'J'"):
        plot_figure("snapshot", [tmp_path], tmp_path / "x.png", field="J")
