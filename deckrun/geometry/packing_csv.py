"""Packings as CSV files, so that a sample made elsewhere (LMGC90, YADE, a
previous deckrun run) can be read with ``particles read FILE``.

Format (version 1)
------------------
Plain comma-separated text, UTF-8::

    # deckrun packing v1            <- '#' starts a comment line, anywhere
    box,0.0,22.4,0.0,22.4           <- optional: box,xmin,xmax,ymin,ymax
    x,y,diameter,angle,shape,n_sides
    1.02,3.51,0.93,0.44,polygon,5
    5.80,2.17,1.11,0.00,disk,0
    3.40,6.02,1.05,2.10,mesh L,0    <- the grain of 'mesh read L.msh'

Columns, named by the header line (any order, names case-insensitive):

=========== ======== ==========================================================
column      required meaning
=========== ======== ==========================================================
x, y        yes      centre (length; the deck's unit)
diameter    yes*     circumdiameter (length); *or ``radius`` = diameter / 2
angle       no       orientation in radians (default 0); at 0 a polygon's first
                     vertex is straight above its centre, a mesh grain is as
                     in its file
shape       no       ``disk`` (also ``circle``, ``sphere``), ``polygon`` or
                     ``polygon K`` (also ``triangle``, ``square``, ``pentagon``,
                     ``hexagon``), or ``mesh NAME``: the grain shape NAME of a
                     ``mesh read`` earlier in the deck
n_sides     no       number of sides, >= 3 for a polygon, 0 for a disk
                     (ignored for shapes ``disk`` and ``mesh NAME``)
=========== ======== ==========================================================

The shape is spelt as the deck's ``shape`` keyword spells it, one word
after another in one field: ``polygon 5``, ``mesh L``. A mesh grain is
placed as ``particle add shape mesh NAME`` places it: x, y is its area
centroid, the diameter twice its circumradius about that centroid (the mesh
is scaled to it), and the angle rotates the mesh file's own orientation
about the centroid. Mesh names are case-sensitive, the shape words are not.

Without ``shape``, a row is a polygon when ``n_sides >= 3`` and a disk
otherwise (so a disk sample needs neither column). Other columns (ids,
velocities...) are ignored. Without a ``box`` line the box is the bounding
box of the particles' circumcircles.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..errors import DeckError
from ..io.atomic import atomic_open
from .packing import Packing

FORMAT_LINE = "# deckrun packing v1"

_SHAPE_ALIASES = {
    "disk": ("disk", 0), "disc": ("disk", 0), "circle": ("disk", 0), "sphere": ("disk", 0),
    "polygon": ("polygon", None), "triangle": ("polygon", 3), "square": ("polygon", 4),
    "pentagon": ("polygon", 5), "hexagon": ("polygon", 6),
}


def read_packing_csv(path, mesh_names=None) -> Packing:
    """Read a packing CSV (format above) into a ``Packing``.

    ``mesh_names``: the grain shapes a ``mesh NAME`` row may name (a
    collection of str); None: any name. Raises ``DeckError`` carrying the
    file and 1-based line of the first problem (missing column, unparsable
    number, unknown shape or mesh name, polygon without n_sides,
    non-positive diameter, no particles), its message naming the column.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DeckError(f"cannot read packing file: {exc.strerror or exc}", file=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise DeckError(f"not a packing CSV: byte 0x{exc.object[exc.start]:02x} at offset "
                        f"{exc.start} is not UTF-8 text", file=str(path)) from None
    return parse_packing_csv(text, file=str(path), mesh_names=mesh_names)


def parse_packing_csv(text: str, file: str | None = None, mesh_names=None) -> Packing:
    """Parse the text of a packing CSV; ``file`` only names it in errors,
    ``mesh_names`` as in ``read_packing_csv``."""
    box = None
    header = None
    rows = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in next(csv.reader([line]))]

        def fail(msg, _lineno=lineno, _raw=raw):
            raise DeckError(msg, file=file, line=_lineno, source_line=_raw)

        if fields[0].lower() == "box":
            if box is not None:
                fail("second 'box' line; expected one box,xmin,xmax,ymin,ymax line")
            if len(fields) != 5:
                fail(f"box line has {len(fields) - 1} values; expected box,xmin,xmax,ymin,ymax")
            try:
                box = tuple(float(v) for v in fields[1:])
            except ValueError:
                fail("box values must be numbers: box,xmin,xmax,ymin,ymax")
            if not np.isfinite(box).all():
                fail(f"box values must be finite numbers, got {box}")
            if not (box[0] < box[1] and box[2] < box[3]):
                fail(f"empty box {box}: expected xmin < xmax and ymin < ymax")
            continue
        if header is None:
            header = [f.lower() for f in fields]
            missing = [c for c in ("x", "y") if c not in header]
            if "diameter" not in header and "radius" not in header:
                missing.append("diameter (or radius)")
            if missing:
                fail(f"header line lacks column(s) {', '.join(missing)}; expected e.g. "
                     "x,y,diameter,angle,shape,n_sides")
            continue
        if len(fields) != len(header):
            fail(f"row has {len(fields)} fields, the header has {len(header)}")
        rows.append((lineno, raw, dict(zip(header, fields))))

    if header is None or not rows:
        raise DeckError("packing file holds no particles; expected a header line "
                        "x,y,diameter,... followed by one row per particle", file=file)

    n = len(rows)
    centres = np.empty((n, 2))
    diameters = np.empty(n)
    angles = np.zeros(n)
    n_sides = np.zeros(n, dtype=np.int64)
    meshes = [""] * n
    for k, (lineno, raw, row) in enumerate(rows):
        def fail(msg, hint=None, _lineno=lineno, _raw=raw):
            raise DeckError(msg, file=file, line=_lineno, source_line=_raw, hint=hint)

        def number(name):
            try:
                value = float(row[name])
            except ValueError:
                fail(f"column {name!r}: {row[name]!r} is not a number")
            if not np.isfinite(value):
                fail(f"column {name!r}: {row[name]!r} is not a finite number")
            return value

        centres[k] = number("x"), number("y")
        diameters[k] = number("diameter") if "diameter" in row else 2.0 * number("radius")
        if not diameters[k] > 0:
            fail(f"diameter must be positive, got {diameters[k]}")
        if row.get("angle", "") != "":
            angles[k] = number("angle")
        sides = None
        if row.get("n_sides", "") != "":
            s = number("n_sides")
            if s != int(s) or (s != 0 and s < 3):
                fail(f"n_sides must be 0 (disk) or an integer >= 3, got {row['n_sides']!r}")
            sides = int(s)
        if row.get("shape", "") != "":
            sides, meshes[k] = _row_shape(row["shape"], sides, mesh_names, fail)
        n_sides[k] = sides or 0

    if box is None:
        r = 0.5 * diameters
        box = (float((centres[:, 0] - r).min()), float((centres[:, 0] + r).max()),
               float((centres[:, 1] - r).min()), float((centres[:, 1] + r).max()))
    return Packing(centres, diameters, angles, n_sides, box,
                   meshes=meshes if any(meshes) else None)


def _row_shape(cell: str, sides: int | None, mesh_names, fail) -> tuple[int, str]:
    """(n_sides, mesh name) of a row whose shape field is ``cell`` and whose
    n_sides column gave ``sides`` (None: empty); ``fail(message, hint)``
    raises the row's DeckError."""
    words = cell.split()
    keyword = words[0].lower()
    if keyword == "mesh":
        if len(words) != 2:
            fail(f"column 'shape': {cell!r} is not a mesh shape; expected 'mesh NAME', "
                 f"NAME a shape read by 'mesh read'")
        name = words[1]
        if mesh_names is not None and name not in mesh_names:
            from ..deck.expression import closest   # the deck's suggestions, loaded on error only
            fail(f"column 'shape': undefined mesh shape '{name}' (read it first with "
                 f"'mesh read FILE name {name}')", closest(name, mesh_names))
        return 0, name
    if keyword not in _SHAPE_ALIASES:
        if len(words) == 1 and mesh_names is not None and words[0] in mesh_names:
            hint = f"mesh {words[0]}"
        else:
            from ..deck.expression import closest
            hint = closest(keyword, [*_SHAPE_ALIASES, "mesh"])
        others = ", ".join(k for k in _SHAPE_ALIASES if k not in ("disk", "polygon"))
        fail(f"column 'shape': unknown shape {cell!r}; expected disk, polygon, polygon K or "
             f"mesh NAME (or {others})", hint)
    shape, implied = _SHAPE_ALIASES[keyword]
    if len(words) > 1:
        implied = None
        if keyword == "polygon" and len(words) == 2 and words[1].isdigit():
            implied = int(words[1])
        if implied is None or implied < 3:
            fail(f"column 'shape': {cell!r} is not a shape; expected disk, polygon K (K >= 3 "
                 f"sides) or mesh NAME")
    if shape == "disk":
        return 0, ""
    if implied is not None:
        if sides not in (None, implied):
            fail(f"column 'n_sides': shape {cell!r} has {implied} sides but n_sides is {sides}")
        return implied, ""
    if sides is None or sides < 3:
        fail("column 'shape': shape polygon needs an n_sides column with a value >= 3 "
             "(or the shape 'polygon K')")
    return sides, ""


def format_packing_csv(packing: Packing, comment: str | None = None) -> str:
    """The CSV text of ``packing`` (format above); numbers round-trip exactly."""
    out = io.StringIO()
    out.write(FORMAT_LINE + "\n")
    if comment:
        for line in comment.splitlines():
            out.write(f"# {line}\n")
    out.write("box," + ",".join(repr(float(v)) for v in packing.box) + "\n")
    out.write("x,y,diameter,angle,shape,n_sides\n")
    for (x, y), d, a, s, mesh in zip(packing.centres, packing.diameters, packing.angles,
                                     packing.n_sides, packing.meshes):
        shape = f"mesh {mesh}" if mesh else "disk" if s == 0 else "polygon"
        out.write(f"{float(x)!r},{float(y)!r},{float(d)!r},{float(a)!r},{shape},{int(s)}\n")
    return out.getvalue()


def write_packing_csv(path, packing: Packing, comment: str | None = None) -> None:
    """Write ``packing`` to ``path`` atomically (temporary file + rename)."""
    with atomic_open(path, "w", newline="") as f:
        f.write(format_packing_csv(packing, comment))
