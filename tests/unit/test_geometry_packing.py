"""Random packings: no overlap, inside the box, requested phi, seeded, fast;
and the packing CSV format."""


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deckrun.errors import DeckError
from deckrun.geometry import (Packing, format_packing_csv, parse_packing_csv,
                              random_packing, read_packing_csv, write_packing_csv)


@pytest.mark.parametrize("shape,n_sides,phi", [("polygon", 5, 0.5), ("disk", 0, 0.5),
                                               ("disk", 0, 0.6)])
def test_paper_sized_packing_is_valid(shape, n_sides, phi):
    # (its speed, 0.4 s for 500 pentagons, is a benchmark figure, not a test)
    p = random_packing(500, shape, n_sides, mean_diameter=1e-3, spread=(0.8, 1.2),
                       phi_target=phi, rng=np.random.default_rng(2026))
    assert p.n == 500
    assert p.packing_fraction == pytest.approx(phi, rel=1e-12)
    assert len(p.circumcircle_overlaps()) == 0
    assert len(p.outside_box()) == 0
    assert p.diameters.min() >= 0.8e-3 and p.diameters.max() <= 1.2e-3
    assert np.all((p.angles >= 0) & (p.angles < 2 * np.pi))
    assert np.all(p.n_sides == n_sides)
    x0, x1, y0, y1 = p.box
    assert x1 - x0 == pytest.approx(y1 - y0)


def test_same_seed_same_packing_other_seed_other_packing():
    a = random_packing(200, "polygon", 5, 1.0, phi_target=0.55, rng=7)
    b = random_packing(200, "polygon", 5, 1.0, phi_target=0.55, rng=np.random.default_rng(7))
    c = random_packing(200, "polygon", 5, 1.0, phi_target=0.55, rng=8)
    for name in ("centres", "diameters", "angles"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.centres, c.centres)
    assert a.box == b.box


def test_too_dense_target_is_refused_with_a_limit():
    with pytest.raises(ValueError, match="phi_target <= 0.5"):
        random_packing(100, "polygon", 5, 1.0, phi_target=0.7, rng=1)


def test_rectangular_box_and_origin():
    p = random_packing(100, "disk", 0, 1.0, phi_target=0.4, rng=3, aspect=2.0,
                       origin=(-5.0, 1.0))
    x0, x1, y0, y1 = p.box
    assert (x0, y0) == (-5.0, 1.0)
    assert (y1 - y0) == pytest.approx(2.0 * (x1 - x0))
    assert len(p.outside_box()) == 0


@settings(max_examples=12, deadline=None, database=None)
@given(n=st.integers(1, 120), phi=st.floats(0.05, 0.55), seed=st.integers(0, 2**32 - 1),
       sides=st.sampled_from([0, 3, 4, 5, 6]))
def test_packings_never_overlap(n, phi, seed, sides):
    shape = "disk" if sides == 0 else "polygon"
    try:
        p = random_packing(n, shape, sides, 1.0, phi_target=phi, rng=seed)
    except (ValueError, RuntimeError) as exc:
        # tiny n at high phi (box smaller than a particle), or a phi the
        # circumcircle-free placement cannot reach (triangles fill 41 % of
        # their circumcircle): a clear error that names phi_target
        assert "phi_target" in str(exc)
        return
    assert len(p.circumcircle_overlaps()) == 0
    assert len(p.outside_box()) == 0


def test_csv_round_trip_is_exact(tmp_path):
    p = random_packing(30, "polygon", 5, 1e-3, phi_target=0.5, rng=11)
    path = tmp_path / "sample.csv"
    write_packing_csv(path, p, comment="made by a test")
    q = read_packing_csv(path)
    assert np.array_equal(p.centres, q.centres)
    assert np.array_equal(p.diameters, q.diameters)
    assert np.array_equal(p.angles, q.angles)
    assert np.array_equal(p.n_sides, q.n_sides)
    assert p.box == q.box
    assert [f.name for f in tmp_path.iterdir()] == ["sample.csv"]     # no temp left


def test_csv_foreign_sample_with_radius_aliases_and_no_box():
    text = """# exported from some other code
id, X, Y, radius, shape, vx
1, 0.0, 0.0, 0.5, disk, 9
2, 2.0, 0.0, 0.25, pentagon, 9
3, 0.0, 3.0, 0.5, circle, 9
"""
    p = parse_packing_csv(text)
    assert list(p.n_sides) == [0, 5, 0]
    assert np.allclose(p.diameters, [1.0, 0.5, 1.0])
    assert np.all(p.angles == 0)
    assert p.box == (-0.5, 2.25, -0.5, 3.5)
    assert list(p.shapes) == ["disk", "polygon", "disk"]


def test_csv_n_sides_alone_decides_shape():
    p = parse_packing_csv("box,0,10,0,10\nx,y,diameter,n_sides\n1,1,1,6\n4,4,1,0\n")
    assert list(p.n_sides) == [6, 0]
    assert p.box == (0.0, 10.0, 0.0, 10.0)


@pytest.mark.parametrize("text,line,words", [
    ("x,y\n1,2\n", 1, "diameter"),
    ("x,y,diameter\n1,2,abc\n", 2, "not a number"),
    ("x,y,diameter,shape\n1,2,1,blob\n", 2, "unknown shape"),
    ("x,y,diameter,shape\n1,2,1,polygon\n", 2, "n_sides"),
    ("x,y,diameter\n1,2,-1\n", 2, "positive"),
    ("box,0,1,0\nx,y,diameter\n", 1, "box"),
    ("x,y,diameter\n1,2\n", 2, "fields"),
])
def test_csv_errors_name_the_line(text, line, words):
    with pytest.raises(DeckError, match=words) as info:
        parse_packing_csv(text, file="sample.csv")
    assert info.value.line == line
    assert info.value.file == "sample.csv"


def test_csv_mesh_shapes_and_the_deck_spelling():
    text = """x,y,diameter,angle,shape,n_sides
0.5,0.25,2e-3,0.7,mesh L,
1.0,0.0,1e-3,0,polygon 6,
2.0,0.0,1e-3,0,"mesh star",0
3.0,0.0,1e-3,0,Disk,
"""
    p = parse_packing_csv(text, mesh_names={"L", "star"})
    assert p.meshes == ("L", "", "star", "")
    assert list(p.n_sides) == [0, 6, 0, 0]
    assert list(p.shapes) == ["mesh", "polygon", "mesh", "disk"]
    assert p.angles[0] == 0.7 and p.diameters[0] == 2e-3
    # a mesh grain's area is its shape's, which the packing does not know
    assert np.isnan(p.areas[[0, 2]]).all() and np.isfinite(p.areas[[1, 3]]).all()
    # without the names, any mesh name is taken (the reader of the packing checks them)
    assert parse_packing_csv(text).meshes == p.meshes
    # no mesh row: no mesh names
    assert parse_packing_csv("x,y,diameter\n0,0,1\n").meshes == ("",)


def test_csv_round_trip_of_mesh_shapes(tmp_path):
    p = Packing([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]], [1.5, 1.0, 1.25], [0.3, 0.0, 6.1],
                [0, 5, 0], (-1, 4, -1, 4), meshes=("L", "", "star"))
    path = tmp_path / "grains.csv"
    write_packing_csv(path, p)
    assert "0.3,mesh L,0\n" in path.read_text()
    q = read_packing_csv(path, mesh_names=("L", "star"))
    assert q.meshes == p.meshes
    assert np.array_equal(q.n_sides, p.n_sides) and np.array_equal(q.angles, p.angles)
    assert np.array_equal(q.centres, p.centres) and np.array_equal(q.diameters, p.diameters)
    assert q.box == p.box
    with pytest.raises(ValueError, match="one word"):
        Packing([[0.0, 0.0]], [1.0], [0.0], 0, (-1, 1, -1, 1), meshes=("my grain",))
    with pytest.raises(ValueError, match="n_sides 0"):
        Packing([[0.0, 0.0]], [1.0], [0.0], 5, (-1, 1, -1, 1), meshes=("L",))


@pytest.mark.parametrize("shape,words,hint", [
    ("mesh Ll", "column 'shape': undefined mesh shape 'Ll' (read it first with "
                "'mesh read FILE name Ll')", "L"),
    ("mesh grain", "column 'shape': undefined mesh shape 'grain'", None),
    ("mesh", "column 'shape': 'mesh' is not a mesh shape; expected 'mesh NAME'", None),
    ("mesh L star", "column 'shape': 'mesh L star' is not a mesh shape", None),
    ("star", "column 'shape': unknown shape 'star'; expected disk, polygon, polygon K or "
             "mesh NAME", "mesh star"),
    ("pentagn", "column 'shape': unknown shape 'pentagn'", "pentagon"),
    ("polygon 2", "column 'shape': 'polygon 2' is not a shape; expected disk, polygon K", None),
    ("pentagon 5", "column 'shape': 'pentagon 5' is not a shape", None),
])
def test_csv_shape_errors_name_line_column_and_closest(shape, words, hint):
    text = f"x,y,diameter,shape\n0,0,1,disk\n1,0,1,{shape}\n"
    with pytest.raises(DeckError) as info:
        parse_packing_csv(text, file="grains.csv", mesh_names={"L", "star"})
    assert info.value.message.startswith(words), info.value.message
    assert (info.value.file, info.value.line, info.value.hint) == ("grains.csv", 3, hint)


def test_csv_polygon_k_agrees_with_n_sides():
    assert list(parse_packing_csv("x,y,diameter,shape,n_sides\n0,0,1,polygon 5,5\n").n_sides) == [5]
    with pytest.raises(DeckError, match="column 'n_sides': shape 'polygon 5' has 5 sides but "
                                        "n_sides is 4"):
        parse_packing_csv("x,y,diameter,shape,n_sides\n0,0,1,polygon 5,4\n")


def test_csv_without_particles_or_file_is_a_deck_error(tmp_path):
    with pytest.raises(DeckError, match="no particles"):
        parse_packing_csv("# nothing\n")
    with pytest.raises(DeckError, match="cannot read"):
        read_packing_csv(tmp_path / "missing.csv")


def test_packing_validates_and_is_read_only():
    p = Packing(np.zeros((2, 2)), [1.0, 1.0], [0.0, 0.0], 5, (0, 1, 0, 1))
    assert list(p.n_sides) == [5, 5]
    with pytest.raises(ValueError):
        p.centres[0, 0] = 1.0
    with pytest.raises(ValueError, match="diameters"):
        Packing(np.zeros((2, 2)), [1.0], [0.0, 0.0], 0, (0, 1, 0, 1))
    assert "0.0" in format_packing_csv(p)
