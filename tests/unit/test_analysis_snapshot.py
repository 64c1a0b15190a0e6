"""Snapshot: defaults, shape checks, immutability."""

import numpy as np
import pytest

from deckrun.analysis import Snapshot, wall_body, wall_index
from deckrun.testing import snapshots


def test_defaults_fill_from_required_fields():
    snap = Snapshot(centre=np.zeros((3, 2)), area=np.ones(3), box=[0, 2, 0, 1])
    assert snap.n_particles == 3 and snap.n_contacts == 0
    np.testing.assert_array_equal(snap.area_initial, snap.area)
    np.testing.assert_array_equal(snap.centre_jam, snap.centre)
    np.testing.assert_array_equal(snap.wall_length, [1, 1, 2, 2])
    assert snap.box_area == 2.0
    np.testing.assert_array_equal(snap.box_centre, [1.0, 0.5])
    assert snap.contact_force.shape == (0, 2) and snap.jam_pairs.shape == (0, 2)


def test_arrays_are_read_only_copies():
    centre = np.zeros((2, 2))
    snap = Snapshot(centre=centre, area=np.ones(2), box=[0, 1, 0, 1])
    centre[0, 0] = 5.0                      # the simulator keeps mutating its arrays
    assert snap.centre[0, 0] == 0.0
    with pytest.raises(ValueError):
        snap.centre[0, 0] = 1.0


def test_shape_mismatch_names_the_field():
    with pytest.raises(ValueError, match="Snapshot.area must have shape"):
        Snapshot(centre=np.zeros((3, 2)), area=np.ones(2), box=[0, 1, 0, 1])
    with pytest.raises(ValueError, match="contact_force"):
        Snapshot(centre=np.zeros((2, 2)), area=np.ones(2), box=[0, 1, 0, 1],
                 contact_body_a=[0], contact_body_b=[1], contact_force=np.zeros((2, 2)))


def test_body_indices_are_checked():
    with pytest.raises(ValueError, match="body index"):
        Snapshot(centre=np.zeros((2, 2)), area=np.ones(2), box=[0, 1, 0, 1],
                 contact_body_a=[0], contact_body_b=[-5])
    with pytest.raises(ValueError, match="two walls"):
        Snapshot(centre=np.zeros((2, 2)), area=np.ones(2), box=[0, 1, 0, 1],
                 contact_body_a=[-1], contact_body_b=[-2])


def test_wall_numbering_and_replace():
    assert [wall_body(w) for w in range(4)] == [-1, -2, -3, -4]
    assert wall_index(-3) == 2
    snap = snapshots.square_lattice()
    moved = snap.replace(box=np.array([0.0, 2.0, 0.0, 8.0]))
    np.testing.assert_array_equal(moved.wall_length, [8, 8, 2, 2])
    assert snap.box[1] == 4.0
