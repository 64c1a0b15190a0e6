"""What a run wrote, as Python objects: the thermo table and the compute
tables as pandas DataFrames, ``run.json`` as a dict, each dump series as
a list of (time, path) with a reader.

:class:`RunResult` reads the files of one output folder when asked (so a
result of a Simulation still running shows the rows written so far); the
dumps and computes it knows are those of the run's settings
(``RunSettings.dumps``, ``RunSettings.computes``). File names are
:mod:`deckrun.io.run_layout`'s; CSV conventions (an empty cell is an
undefined value, read as NaN) :mod:`deckrun.io.csv_output`'s.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from deckrun.analysis.registry import compute_kind
from deckrun.io.pvd import read_pvd
from deckrun.io.run_layout import RUN_INFO_FILE, THERMO_FILE, parse_step_file_name, scalar_file_name


def _relative_id(path: Path, folder: Path) -> str:
    """``path`` relative to ``folder`` (POSIX), or as given when outside it."""
    try:
        return Path(path).resolve().relative_to(Path(folder).resolve()).as_posix()
    except ValueError:
        return Path(path).as_posix()


@dataclass(frozen=True)
class DumpSeries:
    """One ``dump`` of a run: its time series ``STEM.pvd``.

    id: the dump's file stem relative to the output folder (the deck's
    ``file`` value, e.g. ``out/p``); kind: ``particles`` | ``contacts`` |
    ``walls``; pvd: the ``.pvd`` file. A sequence of (time s, path) pairs in
    time order, as the ``.pvd`` lists them: ``series[-1]`` is the last
    dumped state, ``len(series)`` the number of dumped steps.
    """

    id: str
    kind: str
    pvd: Path

    def entries(self) -> list[tuple[float, Path]]:
        """(time s, file) of every dumped step, read from the ``.pvd`` now."""
        if not self.pvd.exists():
            return []
        return [(e.time, self.pvd.parent / e.file) for e in read_pvd(self.pvd)]

    def __len__(self) -> int:
        return len(self.entries())

    def __getitem__(self, i):
        return self.entries()[i]

    def __iter__(self):
        return iter(self.entries())

    @property
    def times(self) -> list[float]:
        """Physical times of the dumped steps (s)."""
        return [t for t, _ in self.entries()]

    @property
    def paths(self) -> list[Path]:
        """The files of the dumped steps."""
        return [p for _, p in self.entries()]

    def read(self, i: int = -1):
        """Dumped step ``i`` (default the last) as a ``meshio.Mesh`` (points
        (n, 3) m, ``triangle`` or ``line`` cells, point, cell and field
        data; see :func:`deckrun.io.vtk_output.read_dump_meshio`: the
        files are LZ4-compressed, which meshio's own reader cannot read)."""
        from deckrun.io.vtk_output import read_dump_meshio

        return read_dump_meshio(self.paths[i])


class RunResult:
    """The outputs of one run in ``folder``.

    status: the deck's exit status (0, or its ``quit N``); simulation: the
    :class:`deckrun.Simulation` that ran (its ``state()`` is the end
    state), or None. The tables are read from the files when asked.
    """

    def __init__(self, folder, simulation=None, status: int = 0):
        self.folder = Path(folder)
        self.simulation = simulation
        self.status = int(status)

    def __repr__(self) -> str:
        return (f"RunResult(folder={str(self.folder)!r}, status={self.status}, "
                f"thermo rows={len(self.thermo)}, dumps={list(self.dumps)}, "
                f"computes={list(self.computes)})")

    @property
    def thermo(self) -> pd.DataFrame:
        """``thermo.csv``: one row per thermo output, one column per thermo
        keyword (NaN where undefined); empty, with the ``thermo`` columns,
        before the first row."""
        path = self.folder / THERMO_FILE
        if path.exists() and path.stat().st_size > 0:
            return pd.read_csv(path)
        columns = () if self.simulation is None else self.simulation.thermo_settings.columns
        return pd.DataFrame(columns=list(columns))

    @property
    def info(self) -> dict:
        """``run.json`` (keys: ``deckrun.io.run_layout.RUN_INFO_KEYS``); {}
        before the first run writes it."""
        path = self.folder / RUN_INFO_FILE
        return json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}

    @property
    def dumps(self) -> dict[str, DumpSeries]:
        """Dump id (the file stem relative to the output folder) -> its
        :class:`DumpSeries`, in the order of the deck's ``dump`` lines."""
        specs = [] if self.simulation is None else self.simulation.dumps
        from deckrun.driver.dumps import dump_style

        out = {}
        for spec in specs:
            stem = Path(spec.path)
            out[_relative_id(stem, self.folder)] = DumpSeries(
                _relative_id(stem, self.folder), spec.kind, dump_style(spec.kind).series_path(stem))
        return out

    @property
    def computes(self) -> dict[str, pd.DataFrame]:
        """Compute ID -> its table: a scalar style's ``ID.csv`` (columns
        ``step``, ``time``, then the style's); a table style's
        ``ID_000123.csv`` files stacked, with their step as the first
        column ``step``. Empty before the first output."""
        specs = {} if self.simulation is None else self.simulation.computes
        return {cid: self._compute_table(spec) for cid, spec in specs.items()}

    def _compute_table(self, spec) -> pd.DataFrame:
        path = Path(spec.path) if spec.path is not None else self.folder / spec.id
        if path.suffix == ".csv":
            path = path.with_suffix("")
        if compute_kind(spec.style, **spec.options) == "scalar":
            file = path.parent / scalar_file_name(path.name)
            if file.exists() and file.stat().st_size > 0:
                return pd.read_csv(file)
            return pd.DataFrame(columns=["step", "time"])
        tables = []
        for file in sorted(path.parent.glob(f"{path.name}_*.csv")):
            parsed = parse_step_file_name(file.name)
            if parsed is None or parsed[0] != path.name:
                continue
            table = pd.read_csv(file)
            table.insert(0, "step", parsed[1])
            tables.append(table)
        if not tables:
            return pd.DataFrame(columns=["step"])
        return pd.concat(tables, ignore_index=True)
