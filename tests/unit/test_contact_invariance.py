"""Rigid motions of the whole scene rotate the normals and keep the gaps."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from deckrun.contact import detect_contacts
from deckrun.testing.scenes import lattice_scene, transformed

SCENE = lattice_scene(40, spacing=0.93, disk_fraction=0.25, polydispersity=0.1, wobble=0.01, seed=11)
BASE = detect_contacts(SCENE)


def keyed(c):
    """Contacts keyed by (A, B, node); disks and walls have one contact per pair."""
    return {(int(a), int(b), int(n)): k for k, (a, b, n) in enumerate(zip(c.body_a, c.body_b, c.node_a))}


@settings(max_examples=8, deadline=None, derandomize=True)
@given(angle=st.floats(-np.pi, np.pi), dx=st.floats(-50.0, 50.0), dy=st.floats(-50.0, 50.0))
def test_rotating_and_translating_the_scene(angle, dx, dy):
    moved = detect_contacts(transformed(SCENE, angle, (dx, dy)))
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    base, new = keyed(BASE), keyed(moved)
    # Contacts with a gap within round-off of the alert distance may flip; none here:
    assert np.all(np.abs(BASE.gap - SCENE.alert) > 1e-9)
    assert base.keys() == new.keys()
    i = np.array([base[k] for k in base])
    j = np.array([new[k] for k in base])
    np.testing.assert_allclose(moved.gap[j], BASE.gap[i], atol=1e-11)
    np.testing.assert_allclose(moved.normal[j], BASE.normal[i] @ rot.T, atol=1e-8)
    np.testing.assert_allclose(moved.point[j], BASE.point[i] @ rot.T + [dx, dy], atol=1e-11)
    # segment choice is geometric, so it is kept too (away from ties)
    np.testing.assert_array_equal(moved.seg_b[j], BASE.seg_b[i])
