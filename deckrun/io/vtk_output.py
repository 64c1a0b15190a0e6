"""VTK XML writers for particles (.vtu), contacts and walls (.vtp).

Pure functions of arrays: nothing here knows the simulator's classes. Files
are XML with *appended raw binary* data, LZ4 compression and UInt64 block
headers (DESIGN section 5: vtk's defaults, base64 + zlib + UInt32, are about
20x slower and break above 2 GB). meshio 5.3 cannot decompress LZ4: pass
``compressor="zlib"`` for files meant for meshio. Each file is written to a hidden
temporary name in the same folder and renamed onto the target, so a killed
run never leaves a torn file.

Array conventions (what ParaView expects of a 2D simulation):
points become 3D with z = 0; a 2-vector ``(k, 2)`` is padded to 3
components; a 2x2 or 3x3 tensor ``(k, 2, 2)`` / ``(k, 3, 3)`` becomes 9
components (row-major, 2x2 padded with zeros); ``(k,)`` is a scalar; any
other ``(k, c)`` is written with c components as given. Booleans are
written as UInt8. Units are whatever the caller's arrays hold (SI in a run).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from vtkmodules.util import numpy_support
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import (VTK_QUADRATIC_TRIANGLE, VTK_TRIANGLE,
                                           vtkCellArray, vtkPolyData, vtkUnstructuredGrid)
from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter, vtkXMLUnstructuredGridWriter

from .atomic import atomic_path

CELL_TYPES = {"T3": (VTK_TRIANGLE, 3), "T6": (VTK_QUADRATIC_TRIANGLE, 6)}


def vtk_array(name: str, values, n: int):
    """A named vtk data array from ``values`` with first dimension ``n``,
    following the module's component conventions (see module docstring)."""
    a = np.asarray(values)
    if a.shape[:1] != (n,):
        raise ValueError(f"array {name!r} has shape {a.shape}; expected first dimension {n}")
    if a.dtype == bool:
        a = a.astype(np.uint8)
    if a.dtype.kind not in "iuf":
        raise ValueError(f"array {name!r}: dtype {a.dtype} is not numeric")
    if a.ndim == 2 and a.shape[1] == 2:
        a = np.concatenate((a, np.zeros((n, 1), dtype=a.dtype)), axis=1)
    elif a.ndim == 3:
        if a.shape[1:] == (2, 2):
            t = np.zeros((n, 3, 3), dtype=a.dtype)
            t[:, :2, :2] = a
            a = t
        if a.shape[1:] != (3, 3):
            raise ValueError(f"array {name!r}: tensor shape {a.shape[1:]}; expected 2x2 or 3x3")
        a = a.reshape(n, 9)
    elif a.ndim > 3:
        raise ValueError(f"array {name!r}: {a.ndim} dimensions; expected at most 3")
    arr = numpy_support.numpy_to_vtk(np.ascontiguousarray(a), deep=True)
    arr.SetName(name)
    return arr


def _points3(points, name="points"):
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (n, 2) or (n, 3), got {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack((p, np.zeros(len(p))))
    pts = vtkPoints()
    pts.SetData(numpy_support.numpy_to_vtk(np.ascontiguousarray(p), deep=True))
    return pts


def _cell_array(connectivity: np.ndarray) -> vtkCellArray:
    """vtkCellArray of equal-size cells from a (m, k) index array."""
    m, k = connectivity.shape
    offsets = np.arange(0, (m + 1) * k, k, dtype=np.int64)
    cells = vtkCellArray()
    cells.SetData(numpy_support.numpy_to_vtkIdTypeArray(offsets, deep=True),
                  numpy_support.numpy_to_vtkIdTypeArray(
                      np.ascontiguousarray(connectivity.reshape(-1), dtype=np.int64), deep=True))
    return cells


def _attach(dataset, point_data, cell_data, n_points, n_cells, time):
    for name, values in (point_data or {}).items():
        dataset.GetPointData().AddArray(vtk_array(name, values, n_points))
    for name, values in (cell_data or {}).items():
        dataset.GetCellData().AddArray(vtk_array(name, values, n_cells))
    if time is not None:
        # ParaView reads the physical time of a lone file from this field
        dataset.GetFieldData().AddArray(vtk_array("TimeValue", np.array([float(time)]), 1))


COMPRESSORS = ("lz4", "zlib", "none")


def _write(writer, dataset, path, compressor="lz4") -> Path:
    writer.SetInputData(dataset)
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()          # raw bytes, not base64
    if compressor == "lz4":
        writer.SetCompressorTypeToLZ4()
    elif compressor == "zlib":
        writer.SetCompressorTypeToZLib()
    elif compressor == "none":
        writer.SetCompressorTypeToNone()
    else:
        raise ValueError(f"compressor must be one of {', '.join(COMPRESSORS)}, "
                         f"got {compressor!r}")
    writer.SetHeaderTypeToUInt64()
    path = Path(path)
    with atomic_path(path) as tmp:
        writer.SetFileName(str(tmp))
        if writer.Write() != 1:
            raise OSError(f"vtk could not write {path}")
    return path


def write_particles_vtu(path, points, cells, cell_kind: str = "T3", point_data=None,
                        cell_data=None, time: float | None = None,
                        compressor: str = "lz4") -> Path:
    """Write a triangle mesh (all particles of a dump, concatenated) as .vtu.

    Parameters
    ----------
    path : target file (``.vtu``); its folder is created if missing
    points : ndarray(shape=[n, 2] or [n, 3]) node coordinates (length)
    cells : ndarray(shape=[m, 3] or [m, 6], int) node indices; ``"T6"``
        order: corners then mid-sides 01, 12, 20 (= VTK_QUADRATIC_TRIANGLE)
    cell_kind : ``"T3"`` (VTK_TRIANGLE) or ``"T6"``
    point_data : {name: (n,) | (n, 2) | (n, 3) | (n, c)} e.g. displacement,
        velocity
    cell_data : {name: (m,) | (m, c) | (m, 2, 2) | (m, 3, 3)} e.g. stress,
        pressure, particle id
    time : physical time, stored as field data ``TimeValue`` (optional)
    compressor : ``"lz4"`` (default, fast), ``"zlib"`` (for readers without
        LZ4, e.g. meshio 5.3) or ``"none"``

    Returns the path written.
    """
    if cell_kind not in CELL_TYPES:
        raise ValueError(f"cell_kind must be T3 or T6, got {cell_kind!r}")
    vtk_type, k = CELL_TYPES[cell_kind]
    conn = np.asarray(cells, dtype=np.int64)
    if conn.ndim != 2 or conn.shape[1] != k:
        raise ValueError(f"{cell_kind} cells must have shape (m, {k}), got {conn.shape}")
    pts = _points3(points)
    n = pts.GetNumberOfPoints()
    if conn.size and (conn.min() < 0 or conn.max() >= n):
        raise ValueError(f"cells refer to points outside 0..{n - 1}")
    grid = vtkUnstructuredGrid()
    grid.SetPoints(pts)
    grid.SetCells(vtk_type, _cell_array(conn))
    _attach(grid, point_data, cell_data, n, len(conn), time)
    return _write(vtkXMLUnstructuredGridWriter(), grid, path, compressor)


def _write_lines(path, points, lines, point_data, cell_data, time, compressor) -> Path:
    poly = vtkPolyData()
    poly.SetPoints(_points3(points))
    poly.SetLines(_cell_array(lines))
    _attach(poly, point_data, cell_data, len(points), len(lines), time)
    return _write(vtkXMLPolyDataWriter(), poly, path, compressor)


def write_contacts_vtp(path, centres_a, centres_b, point_data=None, cell_data=None,
                       time: float | None = None, compressor: str = "lz4") -> Path:
    """Write the contact network as .vtp: one line cell per contacting pair.

    Parameters
    ----------
    centres_a, centres_b : ndarray(shape=[k, 2]) centres of the two particles
        of each pair (length); a wall contact may use the contact point as b
    point_data : {name: (2k, ...)} values at the line ends; points 0..k-1 are
        the a ends, k..2k-1 the b ends (optional, rarely needed)
    cell_data : {name: (k,) | (k, c)} per pair, e.g. normal force,
        tangential force, status (0 stick / 1 slip), strong flag
    time : physical time as field data ``TimeValue`` (optional)
    compressor : as for ``write_particles_vtu``

    ``k = 0`` writes a valid empty file. Returns the path written.
    """
    a = np.asarray(centres_a, dtype=float).reshape(-1, 2)
    b = np.asarray(centres_b, dtype=float).reshape(-1, 2)
    if a.shape != b.shape:
        raise ValueError(f"centres_a {a.shape} and centres_b {b.shape} differ")
    k = len(a)
    lines = np.column_stack((np.arange(k), np.arange(k, 2 * k))).astype(np.int64)
    return _write_lines(path, np.concatenate((a, b)), lines, point_data, cell_data, time,
                        compressor)


def write_walls_vtp(path, segments, cell_data=None, time: float | None = None,
                    compressor: str = "lz4") -> Path:
    """Write walls as .vtp line cells.

    segments : ndarray(shape=[w, 2, 2]) end points (length) of each wall
    cell_data : {name: (w,) | (w, c)} per wall, e.g. force, velocity
    time, compressor : as for ``write_particles_vtu``
    Returns the path written.
    """
    s = np.asarray(segments, dtype=float)
    if s.ndim != 3 or s.shape[1:] != (2, 2):
        s = s.reshape(-1, 2, 2)
    w = len(s)
    lines = np.arange(2 * w, dtype=np.int64).reshape(w, 2)
    return _write_lines(path, s.reshape(-1, 2), lines, None, cell_data, time, compressor)


def read_dump(path):
    """Read back one of our dumps (``.vtu`` particles, ``.vtp`` contacts or
    walls) with vtk's XML readers (meshio reads no LZ4 blocks).

    Returns (points (n, 3) m, connectivity (flat int: the triangles of a
    ``.vtu``, the line pairs of a ``.vtp``), point_data {name: array},
    cell_data {name: array})."""
    path, vtu, data, points = _read_xml(path)
    cells = data.GetCells() if vtu else data.GetLines()
    conn = numpy_support.vtk_to_numpy(cells.GetConnectivityArray())
    return points, conn, _arrays(data.GetPointData()), _arrays(data.GetCellData())


def _read_xml(path):
    """(path, whether it is a .vtu, the vtk data set, its points (n, 3) float m)
    of a dump read with vtk's XML reader for its suffix."""
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader

    path = Path(path)
    vtu = path.suffix == ".vtu"
    reader = vtkXMLUnstructuredGridReader() if vtu else vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    data = reader.GetOutput()
    points = numpy_support.vtk_to_numpy(data.GetPoints().GetData()).astype(float) \
        if data.GetPoints() else np.zeros((0, 3))
    return path, vtu, data, points


def _arrays(fields):
    """{name: array} of a vtk point or cell data set."""
    return {fields.GetArrayName(i): numpy_support.vtk_to_numpy(fields.GetArray(i))
            for i in range(fields.GetNumberOfArrays())}


def _cell_types(grid):
    """The per-cell type array of an unstructured grid (``GetCellTypes()``
    since vtk 9.6, ``GetCellTypesArray()`` before)."""
    try:
        types = grid.GetCellTypes()
        if hasattr(types, "GetNumberOfTuples"):
            return types
    except TypeError:             # vtk < 9.6: GetCellTypes(vtkCellTypes) fills its argument
        pass
    return grid.GetCellTypesArray()


#: vtk cell type -> meshio cell block type, for the cells our dumps hold
_MESHIO_TYPES = {VTK_TRIANGLE: "triangle", VTK_QUADRATIC_TRIANGLE: "triangle6", 3: "line"}


def read_dump_meshio(path):
    """One of our dumps as a ``meshio.Mesh``, read with vtk's XML readers.

    meshio 5.3 has no LZ4 decompressor (``meshio.read`` fails with
    ``KeyError: 'vtkLZ4DataCompressor'`` on every dump a run writes) and no
    ``.vtp`` reader, so the file is read by vtk and handed to meshio's data
    model: points (n, 3), cell blocks (``triangle`` for a ``.vtu``,
    ``line`` for a ``.vtp``), point data, cell data (one array per block)
    and field data (``TimeValue``). For a ``.vtu`` these are exactly what
    ``meshio.read`` gives for the same data written with
    ``compressor="zlib"`` (``tests/unit/test_python_api.py`` compares the
    two)."""
    import meshio

    path, vtu, data, points = _read_xml(path)
    cells = data.GetCells() if vtu else data.GetLines()
    conn = numpy_support.vtk_to_numpy(cells.GetConnectivityArray()).astype(np.int64)
    offsets = numpy_support.vtk_to_numpy(cells.GetOffsetsArray()).astype(np.int64)
    if vtu:
        types = numpy_support.vtk_to_numpy(_cell_types(data)).astype(np.int64)
    else:
        types = np.full(len(offsets) - 1, 3, np.int64)
    # consecutive cells of one type form one meshio block
    starts = np.flatnonzero(np.r_[True, types[1:] != types[:-1]]) if len(types) else np.zeros(0, int)
    ends = np.r_[starts[1:], len(types)]
    blocks, spans = [], []
    for a, b in zip(starts, ends):
        kind = _MESHIO_TYPES.get(int(types[a]))
        if kind is None:
            raise ValueError(f"{path}: vtk cell type {int(types[a])} is not one of our dumps' cells")
        width = int(offsets[a + 1] - offsets[a])
        blocks.append((kind, conn[offsets[a]:offsets[b]].reshape(b - a, width)))
        spans.append((a, b))

    cell_data = {name: [values[a:b] for a, b in spans]
                 for name, values in _arrays(data.GetCellData()).items()}
    return meshio.Mesh(points, blocks, point_data=_arrays(data.GetPointData()),
                       cell_data=cell_data, field_data=_arrays(data.GetFieldData()))


def write_reduced_dump(source, target, keep_point=(), keep_cell=(), compressor="zlib") -> Path:
    """Copy the dump ``source`` (.vtu or .vtp) to ``target`` with only the
    point arrays ``keep_point`` and cell arrays ``keep_cell`` (names; the
    others, and any not present, are dropped), the geometry and the time
    unchanged, written with ``compressor`` (zlib by default: about 3.5x
    smaller than our LZ4 dumps once the stress tensor and velocities are
    gone, and readable by meshio). For data shipped with documentation."""
    _, vtu, data, _ = _read_xml(source)
    for fields, keep in ((data.GetPointData(), keep_point), (data.GetCellData(), keep_cell)):
        names = [fields.GetArrayName(i) for i in range(fields.GetNumberOfArrays())]
        for name in names:
            if name not in keep:
                fields.RemoveArray(name)
    writer = vtkXMLUnstructuredGridWriter() if vtu else vtkXMLPolyDataWriter()
    return _write(writer, data, target, compressor)
