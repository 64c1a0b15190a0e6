"""Participation number and PDF tables."""

import numpy as np
import pytest

from deckrun.analysis import (force_network, normal_force_pdf, pair_normal_forces,
                              participation_number, pdf_table)
from deckrun.testing import snapshots


def test_gamma_equal_forces_is_one():
    assert participation_number(np.full(17, 3.2)) == pytest.approx(1.0)
    net = force_network(snapshots.square_lattice())
    assert participation_number(pair_normal_forces(net)) == pytest.approx(1.0)


def test_gamma_single_force_is_one_over_nc():
    f = np.zeros(25)
    f[7] = 4.0
    assert participation_number(f) == pytest.approx(1 / 25)


def test_gamma_matches_definition_with_q():
    f = np.random.default_rng(0).exponential(size=50)
    q = f / f.sum()
    assert participation_number(f) == pytest.approx(1 / (f.size * np.sum(q * q)))
    assert 1 / f.size <= participation_number(f) <= 1


@pytest.mark.parametrize("scale", ["linear", "log"])
def test_pdf_is_normalised(scale):
    x = np.random.default_rng(1).exponential(size=2000)
    table = pdf_table(x, bins=15, scale=scale)
    width = np.diff(table.edges)
    assert np.sum(table.pdf * width) == pytest.approx(1.0)
    assert table.count.sum() == 2000
    if scale == "log":
        np.testing.assert_allclose(table.edges[1:] / table.edges[:-1],
                                   table.edges[1] / table.edges[0])
        np.testing.assert_allclose(table.centres, np.sqrt(table.edges[1:] * table.edges[:-1]))


def test_pdf_range_excludes_outliers_from_bins_not_from_normalisation():
    table = pdf_table(np.array([0.5, 1.5, 9.0]), bins=2, value_range=(0.0, 2.0))
    assert table.count.tolist() == [1, 1]
    np.testing.assert_allclose(table.pdf, [1 / 3, 1 / 3])


def test_force_pdf_of_lattice_is_one_spike_at_one():
    table = normal_force_pdf(force_network(snapshots.square_lattice()), bins=4,
                             value_range=(0.0, 2.0))
    assert table.count.tolist() == [0, 0, 24, 0]
    assert table.rows()[2][:3] == (1.0, 1.5, 1.25)


def test_force_pdf_walls_option():
    net = force_network(snapshots.square_lattice(3, 3))
    assert pair_normal_forces(net).size == 12
    assert pair_normal_forces(net, include_walls=True).size == 24
    assert normal_force_pdf(net, include_walls=True).n_samples == 24
