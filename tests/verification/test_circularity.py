"""Circularity of undeformed meshed particles equals the closed forms of
REFERENCE.md section A: regular pentagon R_0 = pi / (5 tan(pi/5)) = 0.864806;
a disk polygonised with n boundary edges pi / (n tan(pi/n)). The boundary is
the polyline through all boundary nodes (T6: mid-side nodes included)."""

import math

import pytest

import deckrun.mesh as dm
from deckrun.geometry import circularity, regular_polygon_circularity


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("DECKRUN_CACHE_DIR", str(tmp_path))
    dm.clear_memory_cache()
    yield
    dm.clear_memory_cache()


@pytest.mark.parametrize("element_type", ["T3", "T6"])
def test_meshed_pentagon(element_type):
    mesh = dm.reference_mesh("polygon", 5, 92, element_type)
    r = circularity(mesh.nodes[mesh.boundary])
    assert r == pytest.approx(0.864806, abs=1e-6)
    assert r == pytest.approx(math.pi / (5 * math.tan(math.pi / 5)), rel=1e-13)
    # scale and rotation do not change it
    x = dm.place(mesh, (1.0, 2.0), 1.0e-3, 0.7)
    assert circularity(x[mesh.boundary]) == pytest.approx(r, rel=1e-12)


@pytest.mark.parametrize("element_type", ["T3", "T6"])
def test_meshed_disk(element_type):
    mesh = dm.reference_mesh("disk", 0, 92, element_type)
    n = mesh.n_boundary              # T6: corners and mid-sides, all on the circle
    assert circularity(mesh.nodes[mesh.boundary]) == pytest.approx(
        regular_polygon_circularity(n), abs=1e-6)
    assert circularity(mesh.nodes[mesh.boundary]) == pytest.approx(
        math.pi / (n * math.tan(math.pi / n)), rel=1e-12)
