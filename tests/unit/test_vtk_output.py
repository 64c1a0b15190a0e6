"""VTK writers: read back with vtk's XML readers and (.vtu) with meshio; check
the binary layout DESIGN section 5 asks for; no temporary files left behind.
meshio 5.3 reads neither .vtp nor LZ4 blocks, so it reads zlib-written copies."""

import re

import meshio
import numpy as np
import pytest
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import VTK_LINE, VTK_QUADRATIC_TRIANGLE, VTK_TRIANGLE
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader

from deckrun.io.vtk_output import write_contacts_vtp, write_particles_vtu, write_walls_vtp


def xml_header(path):
    """The XML part of an appended-raw file (before the binary block)."""
    raw = path.read_bytes()
    return raw[: raw.index(b"<AppendedData")].decode() + \
        raw[raw.index(b"<AppendedData"):raw.index(b"<AppendedData") + 40].decode(errors="replace")


def assert_binary_layout(path):
    head = xml_header(path)
    assert 'header_type="UInt64"' in head
    assert 'compressor="vtkLZ4DataCompressor"' in head
    assert re.search(r'<AppendedData encoding="raw"', head)
    formats = set(re.findall(r'format="(\w+)"', head))
    assert formats == {"appended"}


def read_ugrid(path):
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def read_poly(path):
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def two_particles_t3():
    """Two unit squares split in two triangles each, as one dump."""
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    points = np.concatenate((sq, sq + [2.0, 0.0]))
    cells = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    return points, cells


def test_vtu_t3_round_trip_with_vtk_and_meshio(tmp_path):
    rng = np.random.default_rng(0)
    points, cells = two_particles_t3()
    point_data = {"displacement": rng.normal(size=(8, 2)), "velocity": rng.normal(size=(8, 3)),
                  "mass": rng.random(8)}
    stress2 = rng.normal(size=(4, 2, 2))
    cell_data = {"stress": rng.normal(size=(4, 3, 3)), "stress2d": stress2,
                 "pressure": rng.normal(size=4), "particle_id": np.array([0, 0, 1, 1]),
                 "inverted": np.array([False, True, False, False])}
    path = write_particles_vtu(tmp_path / "p_000001.vtu", points, cells, "T3",
                               point_data, cell_data, time=0.25)
    assert path == tmp_path / "p_000001.vtu"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["p_000001.vtu"]
    assert_binary_layout(path)

    grid = read_ugrid(path)
    pts = vtk_to_numpy(grid.GetPoints().GetData())
    assert np.array_equal(pts[:, :2], points) and np.all(pts[:, 2] == 0)
    assert np.array_equal(vtk_to_numpy(grid.GetCells().GetConnectivityArray()), cells.ravel())
    assert all(grid.GetCellType(i) == VTK_TRIANGLE for i in range(4))
    pd, cd = grid.GetPointData(), grid.GetCellData()
    disp = vtk_to_numpy(pd.GetArray("displacement"))
    assert disp.shape == (8, 3) and np.array_equal(disp[:, :2], point_data["displacement"])
    assert np.all(disp[:, 2] == 0)
    assert np.array_equal(vtk_to_numpy(pd.GetArray("velocity")), point_data["velocity"])
    assert np.array_equal(vtk_to_numpy(pd.GetArray("mass")), point_data["mass"])
    assert np.array_equal(vtk_to_numpy(cd.GetArray("stress")), cell_data["stress"].reshape(4, 9))
    s2 = vtk_to_numpy(cd.GetArray("stress2d")).reshape(4, 3, 3)
    assert np.array_equal(s2[:, :2, :2], stress2) and np.all(s2[:, 2, :] == 0)
    assert np.array_equal(vtk_to_numpy(cd.GetArray("particle_id")), [0, 0, 1, 1])
    assert np.array_equal(vtk_to_numpy(cd.GetArray("inverted")), [0, 1, 0, 0])
    assert vtk_to_numpy(grid.GetFieldData().GetArray("TimeValue"))[0] == 0.25

    # meshio 5.3 has no LZ4 decompressor: it reads the same file written with zlib
    zpath = write_particles_vtu(tmp_path / "z.vtu", points, cells, "T3", point_data,
                                cell_data, time=0.25, compressor="zlib")
    assert 'compressor="vtkZLibDataCompressor"' in xml_header(zpath)
    m = meshio.read(zpath)
    assert np.array_equal(m.points[:, :2], points)
    assert [c.type for c in m.cells] == ["triangle"]
    assert np.array_equal(m.cells[0].data, cells)
    assert set(m.point_data) == set(point_data)
    assert set(cell_data) <= set(m.cell_data)
    assert np.array_equal(m.cell_data["pressure"][0], cell_data["pressure"])
    assert np.array_equal(m.cell_data["stress"][0], cell_data["stress"].reshape(4, 9))


def test_vtu_t6_is_a_quadratic_triangle(tmp_path):
    # one curved-edge T6: corners then mid-sides 01, 12, 20
    points = np.array([[0, 0], [1, 0], [0, 1], [0.5, -0.05], [0.5, 0.5], [0, 0.5]], float)
    cells = np.arange(6).reshape(1, 6)
    path = write_particles_vtu(tmp_path / "t6.vtu", points, cells, "T6",
                               cell_data={"J": np.array([1.0])})
    grid = read_ugrid(path)
    assert grid.GetCellType(0) == VTK_QUADRATIC_TRIANGLE
    assert np.array_equal(vtk_to_numpy(grid.GetCells().GetConnectivityArray()), np.arange(6))
    m = meshio.read(write_particles_vtu(tmp_path / "t6z.vtu", points, cells, "T6",
                                        compressor="zlib"))
    assert m.cells[0].type == "triangle6"
    assert np.array_equal(m.points[:, :2], points)
    assert_binary_layout(path)


def test_vtu_rejects_bad_shapes(tmp_path):
    points, cells = two_particles_t3()
    with pytest.raises(ValueError, match="T6 cells"):
        write_particles_vtu(tmp_path / "x.vtu", points, cells, "T6")
    with pytest.raises(ValueError, match="first dimension 4"):
        write_particles_vtu(tmp_path / "x.vtu", points, cells, "T3", cell_data={"p": np.ones(3)})
    with pytest.raises(ValueError, match="outside"):
        write_particles_vtu(tmp_path / "x.vtu", points, cells + 10, "T3")
    with pytest.raises(ValueError, match="compressor"):
        write_particles_vtu(tmp_path / "x.vtu", points, cells, "T3", compressor="gzip")
    assert list(tmp_path.iterdir()) == []


def test_contacts_vtp_round_trip(tmp_path):
    a = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    b = np.array([[1.0, 0.0], [1.0, 1.0], [0.5, 2.5]])
    cell_data = {"normal_force": np.array([1.0, 2.5, 0.1]),
                 "tangential_force": np.array([0.1, -0.2, 0.0]),
                 "status": np.array([0, 1, 0], dtype=np.int8),
                 "strong": np.array([False, True, False])}
    path = write_contacts_vtp(tmp_path / "c_000003.vtp", a, b, cell_data=cell_data, time=1.0)
    assert_binary_layout(path)
    poly = read_poly(path)
    pts = vtk_to_numpy(poly.GetPoints().GetData())
    assert poly.GetNumberOfLines() == 3
    conn = vtk_to_numpy(poly.GetLines().GetConnectivityArray()).reshape(3, 2)
    assert np.array_equal(pts[conn[:, 0], :2], a) and np.array_equal(pts[conn[:, 1], :2], b)
    assert all(poly.GetCellType(i) == VTK_LINE for i in range(3))
    for name, values in cell_data.items():
        assert np.array_equal(vtk_to_numpy(poly.GetCellData().GetArray(name)), values)


def test_empty_contact_network_is_a_valid_file(tmp_path):
    path = write_contacts_vtp(tmp_path / "c0.vtp", np.zeros((0, 2)), np.zeros((0, 2)),
                              cell_data={"normal_force": np.zeros(0)})
    poly = read_poly(path)
    assert poly.GetNumberOfLines() == 0 and poly.GetNumberOfPoints() == 0


def test_walls_vtp(tmp_path):
    seg = np.array([[[0, 0], [4, 0]], [[4, 0], [4, 4]], [[4, 4], [0, 4]], [[0, 4], [0, 0]]],
                   float)
    path = write_walls_vtp(tmp_path / "walls.vtp", seg,
                           {"force": np.array([1.0, 2, 3, 4]),
                            "velocity": np.array([[0, 1], [-1, 0], [0, -1], [1, 0]], float)})
    assert_binary_layout(path)
    poly = read_poly(path)
    pts = vtk_to_numpy(poly.GetPoints().GetData())
    conn = vtk_to_numpy(poly.GetLines().GetConnectivityArray()).reshape(4, 2)
    assert np.array_equal(pts[conn][:, :, :2], seg)
    vel = vtk_to_numpy(poly.GetCellData().GetArray("velocity"))
    assert vel.shape == (4, 3) and np.array_equal(vel[:, :2], [[0, 1], [-1, 0], [0, -1], [1, 0]])


def test_failed_write_leaves_old_file_and_no_temp(tmp_path, monkeypatch):
    points, cells = two_particles_t3()
    path = write_particles_vtu(tmp_path / "p.vtu", points, cells, "T3")
    before = path.read_bytes()
    import vtkmodules.vtkIOXML as xml

    class Broken(xml.vtkXMLUnstructuredGridWriter):
        def Write(self):
            with open(self.GetFileName(), "wb") as f:
                f.write(b"<VTKFile half written")
            raise KeyboardInterrupt       # the run is killed mid-write

    import deckrun.io.vtk_output as out
    monkeypatch.setattr(out, "vtkXMLUnstructuredGridWriter", Broken)
    with pytest.raises(KeyboardInterrupt):
        write_particles_vtu(path, points * 2, cells, "T3")
    assert path.read_bytes() == before
    assert [f.name for f in tmp_path.iterdir()] == ["p.vtu"]
