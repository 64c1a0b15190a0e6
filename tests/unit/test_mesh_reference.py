"""Reference meshes: element counts, quality, orientation, corners, T6
mid-side nodes, caching (a cache hit never touches gmsh), gmsh hygiene."""

import math
import sys

import numpy as np
import pytest

import deckrun.mesh as dm
from deckrun.geometry import regular_polygon_vertices, shape_area
from deckrun.mesh import cache as mesh_cache


@pytest.fixture(scope="module", autouse=True)
def private_cache(tmp_path_factory):
    """Every test of this module uses its own cache folder (never ~/.cache)."""
    mp = pytest.MonkeyPatch()
    folder = tmp_path_factory.mktemp("deckrun-cache")
    mp.setenv("DECKRUN_CACHE_DIR", str(folder))
    dm.clear_memory_cache()
    yield folder
    dm.clear_memory_cache()
    mp.undo()


CASES = [("polygon", 5, m, "T3") for m in (40, 92, 200)] + \
        [("disk", 0, m, "T3") for m in (40, 92, 200)] + \
        [("polygon", 5, 92, "T6"), ("disk", 0, 92, "T6")]


def ids(case):
    return f"{case[0]}{case[1] or ''}-{case[2]}-{case[3]}"


@pytest.fixture(scope="module", params=CASES, ids=ids)
def case(request):
    shape, n_sides, m, etype = request.param
    return request.param, dm.reference_mesh(shape, n_sides, m, etype)


def test_element_count_within_ten_percent(case):
    (_, _, m, etype), mesh = case
    assert abs(mesh.n_elements - m) <= 0.10 * m
    assert mesh.element_type == etype
    assert mesh.elements.shape == (mesh.n_elements, 3 if etype == "T3" else 6)


def test_min_angle_and_positive_ccw_elements(case):
    _, mesh = case
    assert dm.min_angle(mesh) >= 20.0
    assert np.all(dm.element_areas(mesh) > 0)
    assert np.all(dm.triangle_areas(mesh.nodes, mesh.elements) > 0)   # corners ccw
    dm.check_mesh(mesh)


def test_boundary_is_one_ccw_loop_of_every_boundary_node(case):
    (shape, n_sides, _, etype), mesh = case
    b = mesh.boundary
    assert len(np.unique(b)) == len(b)
    assert np.array_equal(b, np.arange(len(b)))          # boundary nodes numbered first
    p = mesh.nodes[b]
    signed = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    assert signed > 0
    # every node on the geometric boundary is in the loop, and no other
    if shape == "disk":
        on = np.isclose(np.hypot(*mesh.nodes.T), 0.5, atol=1e-12)
    else:
        apothem = 0.5 * math.cos(math.pi / n_sides)
        v = regular_polygon_vertices(n_sides, 1.0)
        mids = 0.5 * (v + np.roll(v, -1, axis=0))
        outward = mids / np.linalg.norm(mids, axis=1, keepdims=True)
        on = np.isclose((mesh.nodes @ outward.T).max(axis=1), apothem, atol=1e-12)
    assert np.array_equal(np.flatnonzero(on), np.sort(b))
    # consecutive loop nodes share an element edge
    edges = set()
    for el in mesh.elements:
        pairs = [(0, 1), (1, 2), (2, 0)] if etype == "T3" else \
                [(0, 3), (3, 1), (1, 4), (4, 2), (2, 5), (5, 0)]
        edges.update((int(el[i]), int(el[j])) for i, j in pairs)
    assert all((int(b[i]), int(b[(i + 1) % len(b)])) in edges for i in range(len(b)))


def test_corners_are_exact_mesh_nodes(case):
    (shape, n_sides, _, _), mesh = case
    if shape == "disk":
        assert mesh.corners.size == 0 and mesh.n_sides == 0
        return
    assert len(mesh.corners) == n_sides
    assert np.array_equal(mesh.nodes[mesh.corners], regular_polygon_vertices(n_sides, 1.0))
    assert mesh.corners[0] == mesh.boundary[0]
    pos = [int(np.flatnonzero(mesh.boundary == c)[0]) for c in mesh.corners]
    assert pos == sorted(pos)                               # in ccw loop order


def test_centroid_at_origin_and_area(case):
    (shape, n_sides, _, etype), mesh = case
    assert np.allclose(dm.mesh_centroid(mesh), 0.0, atol=1e-13)
    area = dm.mesh_area(mesh)
    if shape == "polygon":
        assert area == pytest.approx(shape_area("polygon", n_sides, 1.0), rel=1e-13)
    else:
        exact = math.pi / 4
        assert 0.95 * exact < area <= exact + 1e-12
        if etype == "T6":      # curved edges: O(h^4) area error
            assert area == pytest.approx(exact, rel=5e-4)


def test_t6_mid_side_nodes(case):
    (shape, _, _, etype), mesh = case
    if etype != "T6":
        return
    x = mesh.nodes
    el = mesh.elements
    mid_of = {3: (0, 1), 4: (1, 2), 5: (2, 0)}
    boundary = set(mesh.boundary.tolist())
    for k, (i, j) in mid_of.items():
        straight = 0.5 * (x[el[:, i]] + x[el[:, j]])
        on_b = np.array([n in boundary for n in el[:, k]])
        interior = ~on_b
        assert np.allclose(x[el[interior, k]], straight[interior], atol=1e-12)
        if shape == "disk":
            r = np.hypot(*x[el[on_b, k]].T)
            assert np.all(np.abs(r - 0.5) < 1e-12)       # isoparametric: on the circle
        else:
            assert np.allclose(x[el[on_b, k]], straight[on_b], atol=1e-12)
    # the loop alternates corner, mid-side, corner...
    corner_nodes = set(el[:, :3].ravel().tolist())
    flags = [int(n) in corner_nodes for n in mesh.boundary]
    assert flags[0::2] == [True] * (len(flags) // 2) and not any(flags[1::2])


def test_disk_boundary_is_equally_spaced_on_the_circle():
    mesh = dm.reference_mesh("disk", 0, 92, "T3")
    p = mesh.nodes[mesh.boundary]
    assert np.allclose(np.hypot(*p.T), 0.5, atol=1e-15)
    angles = np.unwrap(np.arctan2(p[:, 1], p[:, 0]))
    assert np.allclose(np.diff(angles), 2 * math.pi / len(p), atol=1e-10)
    assert np.allclose(p[0], [0.5, 0.0])


def test_normals_point_outward_and_are_unit(case):
    _, mesh = case
    p = mesh.nodes[mesh.boundary]
    for at in ("nodes", "segments"):
        n = dm.boundary_normals(mesh, at=at)
        assert n.shape == (mesh.n_boundary, 2)
        assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
        ref = p if at == "nodes" else 0.5 * (p + np.roll(p, -1, axis=0))
        assert np.all((n * ref).sum(axis=1) > 0)      # convex shape centred at 0


def test_pentagon_normals_and_boundary_length():
    mesh = dm.reference_mesh("polygon", 5, 92, "T3")
    n = dm.boundary_normals(mesh, at="nodes")
    assert np.allclose(n[mesh.corners], regular_polygon_vertices(5, 2.0))   # bisectors
    assert dm.boundary_length(mesh) == pytest.approx(5 * math.sin(math.pi / 5), rel=1e-14)


def test_place_scales_rotates_translates():
    mesh = dm.reference_mesh("polygon", 5, 92, "T3")
    x = dm.place(mesh, (3.0, -2.0), 2.0, math.pi / 2)
    assert np.allclose(x[mesh.corners[0]], [3.0 - 1.0, -2.0])   # top vertex turned left
    assert dm.mesh_area(mesh, x) == pytest.approx(4 * dm.mesh_area(mesh))
    many = dm.place_many(mesh, [[3.0, -2.0], [0.0, 0.0]], [2.0, 1.0], [math.pi / 2, 0.0])
    assert many.shape == (2, mesh.n_nodes, 2)
    assert np.allclose(many[0], x)
    assert np.allclose(many[1], mesh.nodes)


def test_mesh_is_read_only_and_shared():
    a = dm.reference_mesh("polygon", 5, 92, "T3")
    assert dm.reference_mesh("polygon", 5, 92, "T3-ANP") is a
    with pytest.raises(ValueError):
        a.nodes[0, 0] = 1.0


def test_disk_cache_hit_never_touches_gmsh(monkeypatch, private_cache):
    first = dm.reference_mesh("polygon", 5, 92, "T6")
    files = list((private_cache / "meshes").glob("*.npz"))
    assert any("polygon5_m92_T6" in f.name for f in files)
    assert not list((private_cache / "meshes").glob(".*"))          # no temp files
    dm.clear_memory_cache()
    monkeypatch.setitem(sys.modules, "gmsh", None)      # `import gmsh` now raises

    def no_gmsh(*args, **kwargs):
        raise AssertionError("gmsh called on a cache hit")

    import deckrun.mesh.gmsh_mesher as mesher
    monkeypatch.setattr(mesher, "generate_reference_mesh", no_gmsh)
    again = dm.reference_mesh("polygon", 5, 92, "T6")
    assert again is not first
    for name in ("nodes", "elements", "boundary", "corners"):
        assert np.array_equal(getattr(again, name), getattr(first, name))
    assert (again.shape, again.n_sides, again.element_type) == ("polygon", 5, "T6")


def test_damaged_or_stale_cache_file_is_regenerated(private_cache):
    mesh = dm.reference_mesh("disk", 0, 40, "T3")
    path = private_cache / "meshes" / (dm.mesh_key("disk", 0, 40, "T3") + ".npz")
    path.write_bytes(b"not a zip file")
    dm.clear_memory_cache()
    with pytest.warns(RuntimeWarning, match="regenerating"):
        again = dm.reference_mesh("disk", 0, 40, "T3")
    assert np.array_equal(again.elements, mesh.elements)
    assert dm.load_mesh(path).n_elements == mesh.n_elements


def test_cache_dir_honours_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("DECKRUN_CACHE_DIR", str(tmp_path))
    assert mesh_cache.cache_dir() == tmp_path / "meshes"
    monkeypatch.delenv("DECKRUN_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert mesh_cache.cache_dir() == tmp_path / "xdg" / "deckrun" / "meshes"


def test_gmsh_session_of_the_caller_is_left_alone():
    import gmsh
    from deckrun.mesh.gmsh_mesher import generate_reference_mesh
    gmsh.initialize([], readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 5)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.3)
        gmsh.model.add("users_model")
        gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
        gmsh.model.occ.synchronize()
        mesh, info = generate_reference_mesh("polygon", 6, 60, "T3")
        assert abs(mesh.n_elements - 60) <= 6
        assert gmsh.isInitialized()
        assert gmsh.model.getCurrent() == "users_model"
        assert len(gmsh.model.getEntities(2)) == 1
        assert gmsh.option.getNumber("Mesh.Algorithm") == 5
        assert gmsh.option.getNumber("Mesh.MeshSizeMax") == 0.3
        assert gmsh.option.getNumber("General.Terminal") == 0
    finally:
        gmsh.finalize()
    assert not gmsh.isInitialized()


@pytest.mark.parametrize("kwargs,words", [
    (dict(shape="polygon", n_sides=5, n_elements=1), "cannot mesh polygon \\(5 sides\\) with 1"),
    (dict(shape="hexagon", n_sides=6), "unknown shape"),
    (dict(element_type="Q4"), "unknown element type"),
    (dict(n_elements=0), "positive integer"),
])
def test_impossible_parameters_raise_mesh_error(kwargs, words):
    with pytest.raises(dm.MeshError, match=words):
        dm.reference_mesh(**kwargs, use_disk_cache=False)


def test_reference_mesh_contract_is_validated():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(dm.MeshError, match="elements"):
        dm.ReferenceMesh(nodes, [[0, 1, 2, 3]], "T3", [0, 1, 2], [], "disk", 0)
    with pytest.raises(dm.MeshError, match="outside"):
        dm.ReferenceMesh(nodes, [[0, 1, 5]], "T3", [0, 1, 2], [], "disk", 0)
    with pytest.raises(dm.MeshError, match="n_sides"):
        dm.ReferenceMesh(nodes, [[0, 1, 2]], "T3", [0, 1, 2], [], "polygon", 0)


@pytest.mark.parametrize("shape,n_sides", [("polygon", 5), ("disk", 0)])
def test_t6_mesh_is_the_t3_mesh_plus_mid_side_nodes(shape, n_sides):
    t3 = dm.reference_mesh(shape, n_sides, 92, "T3")
    t6 = dm.reference_mesh(shape, n_sides, 92, "T6")
    assert t6.n_elements == t3.n_elements
    assert t6.n_boundary == 2 * t3.n_boundary
    # same corner triangles (compare coordinates: node numbering differs)
    key3 = sorted(map(tuple, np.round(t3.nodes[t3.elements].reshape(-1, 6), 12)))
    c6 = t6.nodes[t6.elements[:, :3]]
    key6 = sorted(map(tuple, np.round(c6.reshape(-1, 6), 12)))
    assert key3 == key6


# ---------------------------------------------------------------- graded meshes
GRADED = [("polygon", 5, 92, "T3", 40), ("disk", 0, 92, "T3", 40),
          ("polygon", 5, 200, "T3", 60), ("polygon", 5, 92, "T6", 40)]


@pytest.mark.parametrize("shape, n_sides, m, etype, nb", GRADED,
                         ids=lambda v: str(v))
def test_graded_mesh_has_the_boundary_asked_for_and_a_coarser_interior(shape, n_sides, m,
                                                                         etype, nb):
    mesh = dm.reference_mesh(shape, n_sides, m, etype, boundary_nodes=nb)
    uniform = dm.reference_mesh(shape, n_sides, m, etype)
    assert mesh is not uniform
    assert abs(mesh.n_elements - m) <= 0.10 * m
    corners_on_boundary = nb * (2 if etype == "T6" else 1)      # T6: + a mid-side per edge
    assert mesh.boundary.size == corners_on_boundary > uniform.boundary.size
    assert dm.min_angle(mesh) >= 20.0
    dm.check_mesh(mesh)
    if shape == "polygon":
        assert np.allclose(mesh.nodes[mesh.corners], regular_polygon_vertices(n_sides, 1.0))
    # a disk's T3 mesh is the polygon inscribed through its boundary nodes
    area = shape_area(shape, n_sides, 1.0) if shape == "polygon" else \
        0.5 * nb * 0.25 * math.sin(2 * math.pi / nb)
    assert dm.element_areas(mesh).sum() == pytest.approx(area, rel=1e-12)
    # graded: elements with a boundary edge are smaller than the others
    tri = mesh.elements[:, :3]
    on_boundary = np.isin(tri, mesh.boundary).sum(1) >= 2
    areas = dm.triangle_areas(mesh.nodes, tri)
    assert areas[on_boundary].mean() < 0.5 * areas[~on_boundary].mean()


def test_graded_mesh_reproduces_an_affine_patch():
    from deckrun.fem import Material, element_fields
    from deckrun.fem.statics import solve_static
    mesh = dm.reference_mesh("polygon", 5, 92, "T3", boundary_nodes=40)
    mat = Material("neohookean", 1.0, 0.495, 1.0)
    A = np.array([[0.8, 0.3], [-0.1, 1.1]])
    u_aff = mesh.nodes @ (A - np.eye(2)).T
    b = mesh.boundary
    r = solve_static("T3-ANP", mat, mesh.nodes, mesh.elements,
                     fixed_dofs=np.concatenate([2 * b, 2 * b + 1]),
                     fixed_values=np.concatenate([u_aff[b, 0], u_aff[b, 1]]), n_steps=2)
    assert np.abs(r.u - u_aff).max() < 1e-10       # as in test_fem_patch
    J = element_fields("T3-ANP", mat, mesh.nodes, mesh.elements, r.u[None])["J"]
    assert np.allclose(J, np.linalg.det(A), atol=1e-10)


def test_graded_mesh_errors_name_what_is_possible():
    with pytest.raises(dm.MeshError, match=r"multiple of 5 boundary nodes .*nearest: 40 or 45"):
        dm.reference_mesh("polygon", 5, 92, "T3", boundary_nodes=42)
    with pytest.raises(dm.MeshError, match=r"92 triangles cannot span 100 boundary nodes"):
        dm.reference_mesh("disk", 0, 92, "T3", boundary_nodes=100)
    with pytest.raises(dm.MeshError, match=r"at least 6 boundary nodes"):
        dm.reference_mesh("disk", 0, 92, "T3", boundary_nodes=4)


DECK = """units si
seed 3
material rubber neohookean E 1e6 nu 0.495 density 1000
particles create 4 shape polygon 5 diameter 1e-3 material rubber
mesh triangles 92 boundary {nb}
walls box
solver nlgs tol 1e-4 soften start
run 1
"""


def test_deck_graded_mesh_and_its_error_at_the_mesh_line(tmp_path, monkeypatch):
    import io

    from deckrun.deck.diagnostics import first_line
    from deckrun.errors import DeckError
    from deckrun.interpreter import Interpreter
    monkeypatch.chdir(tmp_path)
    interp = Interpreter(stdout=io.StringIO(), output_dir=tmp_path)
    interp.run_text(DECK.format(nb=40))
    grp = interp.sim.scene.engine.store.groups[0]
    assert (len(grp), grp.nb) == (4, 40)
    uniform = dm.reference_mesh("polygon", 5, 92, "T3")
    # the default step follows the smaller boundary elements
    h = interp.sim.scene.default_timestep(soft=True)
    interp2 = Interpreter(stdout=io.StringIO(), output_dir=tmp_path / "u")
    interp2.run_text(DECK.replace("mesh triangles 92 boundary {nb}\n", ""))
    assert interp2.sim.scene.engine.store.groups[0].nb == uniform.boundary.size
    assert h < 0.7 * interp2.sim.scene.default_timestep(soft=True)
    (tmp_path / "m.deck").write_text(DECK.format(nb=42))
    with pytest.raises(DeckError) as err:
        Interpreter(stdout=io.StringIO(), output_dir=tmp_path / "e").run_file("m.deck")
    assert first_line(err.value).startswith("m.deck:5:19: error: mesh boundary 42: a polygon (5 sides) "
                                     "needs a multiple of 5 boundary nodes")
