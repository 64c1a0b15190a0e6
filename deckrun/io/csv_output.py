"""CSV output: the thermo log, atomic table files, and per-compute writers.

Numbers are written in their shortest round-trip form (``repr`` of a
float), integers as integers. A NaN is a statistic that is undefined by
definition (Z and Gamma before any contact carries a force, a ratio over
zero elastic energy, ...): it is written as an *empty cell*, never as
``nan``, so that a ``nan`` in an output file can only mean a defect (the
engine itself stops on a non-finite state). numpy, pandas and
``deckrun.plots`` read an empty cell as missing (NaN). Files are plain
RFC-4180 CSV with one header row.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from deckrun.errors import DeckrunError
from deckrun.io.atomic import atomic_open
from deckrun.io.run_layout import scalar_file_name, step_file_name


def format_value(value) -> str:
    """One CSV cell: ints as ints, floats shortest round-trip, NaN (undefined) empty."""
    if isinstance(value, (bool, np.bool_)):
        return str(int(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return ""
        return repr(v)
    return str(value)


def _format_row(row) -> list[str]:
    return [format_value(v) for v in row]


def _csv_text(header: Sequence[str] | None, rows: Iterable) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    if header is not None:
        writer.writerow(list(header))
    for row in rows:
        writer.writerow(_format_row(row))
    return buffer.getvalue()


def write_table_csv(path, header: Sequence[str], rows: Iterable) -> Path:
    """Write a whole CSV table atomically (:func:`deckrun.io.atomic.atomic_open`,
    flushed to disk before the rename); returns the path.

    A reader (or a killed run) sees either the old file or the complete new
    one; the folder is created if needed; the file gets the umask's mode.
    """
    path = Path(path)
    text = _csv_text(header, rows)
    with atomic_open(path, "w", fsync=True, newline="") as handle:
        handle.write(text)
    return path


def read_csv(path):
    """Header and rows (as strings) of a CSV file written here."""
    with open(path, newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        return header, list(reader)


class ThermoCSV:
    """Append-only CSV log of thermo rows (``thermo.csv``, see
    :mod:`deckrun.io.run_layout`).

    Parameters
    ----------
    path : str or Path
    columns : sequence of str   column names (the thermo keywords)
    resume : bool               True (default): an existing file with the same
                                header is continued; False: it is replaced
    after_step : int or None    when resuming from a restart at this step, rows
                                with a larger ``step`` are dropped first (the
                                file is rewritten atomically), so a resumed run
                                does not duplicate the steps it recomputes

    The header is written once; every row is flushed as it is written, so the
    file is readable while the run goes on and complete up to the last row if
    it is killed. A resumed file whose header differs raises DeckrunError.
    """

    def __init__(self, path, columns: Sequence[str], resume: bool = True,
                 after_step: int | None = None):
        self.path = Path(path)
        self.columns = tuple(columns)
        if not self.columns:
            raise ValueError("ThermoCSV needs at least one column")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        exists = self.path.exists() and self.path.stat().st_size > 0
        if exists and resume:
            header, rows = read_csv(self.path)
            if tuple(header or ()) != self.columns:
                raise DeckrunError(
                    f"cannot resume {self.path}: its columns {header} differ from "
                    f"{list(self.columns)}; remove the file or keep the same thermo keywords")
            if after_step is not None and "step" in self.columns:
                k = self.columns.index("step")
                kept = [r for r in rows if len(r) > k and _as_number(r[k]) <= after_step]
                if len(kept) != len(rows):
                    write_table_csv(self.path, self.columns, kept)
            if self._missing_final_newline():
                with open(self.path, "a", newline="") as handle:
                    handle.write("\n")
        else:
            write_table_csv(self.path, self.columns, [])
        self._handle = open(self.path, "a", newline="")
        self._writer = csv.writer(self._handle, lineterminator="\n")

    def _missing_final_newline(self) -> bool:
        with open(self.path, "rb") as handle:
            handle.seek(-1, os.SEEK_END)
            return handle.read(1) != b"\n"

    def write(self, values) -> None:
        """Append one row: a mapping keyed by column, or a sequence in column order."""
        if isinstance(values, dict):
            missing = [c for c in self.columns if c not in values]
            if missing:
                raise KeyError(f"thermo row lacks columns {missing}")
            row = [values[c] for c in self.columns]
        else:
            row = list(values)
            if len(row) != len(self.columns):
                raise ValueError(f"thermo row has {len(row)} values for "
                                 f"{len(self.columns)} columns")
        self._writer.writerow(_format_row(row))
        self._handle.flush()

    def close(self) -> None:
        """Close the file (further writes fail)."""
        if not self._handle.closed:
            self._handle.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _as_number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.inf


class ComputeCSV:
    """CSV output of one compute, one call per output step.

    Scalar computes (one row per step) append ``step, time, <header>`` rows
    to ``<folder>/<name>.csv`` through a :class:`ThermoCSV`. Table computes
    (distributions) write one file per step, ``<folder>/<name>_000123.csv``
    (step zero-padded to 6 digits), atomically.

    Parameters
    ----------
    folder : str or Path
    name : str            file stem, usually the compute's id in the deck
    kind : "scalar" | "table"
    resume, after_step :  as for :class:`ThermoCSV` (scalar computes)
    """

    def __init__(self, folder, name: str, kind: str, resume: bool = True,
                 after_step: int | None = None):
        if kind not in ("scalar", "table"):
            raise ValueError(f"compute output kind must be 'scalar' or 'table', got {kind!r}")
        self.folder = Path(folder)
        self.name = name
        self.kind = kind
        self.resume = resume
        self.after_step = after_step
        self._log: ThermoCSV | None = None

    @property
    def scalar_path(self) -> Path:
        """The file of a scalar compute."""
        return self.folder / scalar_file_name(self.name)

    def table_path(self, step: int) -> Path:
        """The file of a table compute at ``step``."""
        return self.folder / step_file_name(self.name, step)

    def write(self, step: int, time: float, header: Sequence[str], rows) -> Path:
        """Write one output step; returns the file written."""
        rows = list(rows)
        if self.kind == "table":
            return write_table_csv(self.table_path(step), header, rows)
        columns = ("step", "time", *header)
        if self._log is None:
            self._log = ThermoCSV(self.scalar_path, columns,
                                  resume=self.resume, after_step=self.after_step)
        elif columns != self._log.columns:
            raise ValueError(f"compute {self.name}: columns changed from "
                             f"{list(self._log.columns[2:])} to {list(header)}")
        for row in rows:
            self._log.write((int(step), float(time), *row))
        return self.scalar_path

    def close(self) -> None:
        """Close the scalar log, if open."""
        if self._log is not None:
            self._log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
