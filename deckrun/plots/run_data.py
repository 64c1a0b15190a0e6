"""Read one run's output folder: thermo.csv, compute CSVs and run.json.

A run folder holds

* ``thermo.csv`` - one row per thermo output step, columns among ``step time
  dt phi phi_initial P P_stress PE Z Z_pp gamma R theta eps eps_l nlgs_sweeps
  nlgs_error`` (phi dimensionless, P in Pa, PE = P/E dimensionless);
* scalar compute logs ``ID.csv`` - columns ``step, time`` then the compute's
  own (e.g. ``compute ID particle_stress output summary``: ``mean_P_i, SD_rel, n``);
* table compute files ``ID_000123.csv`` - one distribution per output step
  (``connectivity``: ``c, count, P_c``; ``force_pdf`` / ``particle_stress``:
  ``bin_left, bin_right, bin_centre, count, pdf``);
* ``run.json`` (optional) - metadata, see :data:`META_KEYS`.

The names are those of :mod:`deckrun.io.run_layout`, which the writers use.

A column is looked up in ``thermo.csv`` first, then in the scalar compute
logs (alphabetical); two columns from different files are joined on
``step``. Anything missing raises :class:`PlotDataError` naming the folder,
the file and the column, with a hint on how to record it.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from deckrun.errors import EXIT_DECK_ERROR, DeckrunError
from deckrun.io.run_layout import (RUN_INFO_FILE as META_FILE, RUN_INFO_KEYS,
                                   THERMO_FILE, parse_step_file_name, step_file_name)

#: run.json keys read by the plots: key -> (type the value is converted to,
#: meaning, from deckrun.io.run_layout.RUN_INFO_KEYS). Aliases in META_ALIASES.
META_KEYS: dict[str, tuple[type, str]] = {
    key: (kind, RUN_INFO_KEYS[key].doc)
    for key, kind in (("label", str), ("shape", str), ("n_sides", int), ("n_particles", int),
                      ("mu", float),
                      ("E", float), ("phi_jam", float), ("Z_jam", float),
                      ("Z_pp_jam", float), ("Z_Nc_jam", float))}
META_ALIASES = {"phi_0": "phi_jam", "Z_0": "Z_jam", "z_jam": "Z_jam", "n_s": "n_sides"}

#: how to get each column recorded (used in error messages)
COLUMN_HINTS = {
    "phi": "add phi to the thermo keywords (or a 'compute ID phi')",
    "phi_initial": "add phi_initial to the thermo keywords (or a 'compute ID phi')",
    "PE": "add PE (or P, with E in run.json / --E) to the thermo keywords",
    "P": "add P to the thermo keywords",
    "Z": "add Z to the thermo keywords (or a 'compute ID coordination')",
    "gamma": "add gamma to the thermo keywords (or a 'compute ID gamma')",
    "R": "add R to the thermo keywords (or a 'compute ID circularity')",
    "theta": "add theta to the thermo keywords (or 'compute ID rearrangement output summary')",
    "eps_l": "add eps_l to the thermo keywords (or a 'compute ID local_strain')",
    "eps_l_paper": "add eps_l_paper to the thermo keywords (or a 'compute ID local_strain')",
    "eps_l_persist": "add eps_l_persist to the thermo keywords (or a 'compute ID "
                     "local_strain')",
    "eps": "add eps to the thermo keywords, or give phi_jam in run.json / --phi-jam",
    "SD_rel": "add 'compute ID particle_stress output summary' to the deck",
}


#: the packing fraction a figure plots (``--phi-from``): the thermo column of each
#: choice -- current (deformed) areas, ours and REFERENCE.md's; undeformed areas
PHI_COLUMNS = {"current": "phi", "initial": "phi_initial"}
#: the coordination a figure plots (``--z-from``): thermo column -> the run.json key of
#: its value at jamming. Z: a wall contact counted for its particle (the default);
#: Z_pp: particle pairs only; Z_Nc: 2 N_c / N_p, a wall contact counted twice
Z_COLUMNS = {"Z": "Z_jam", "Z_pp": "Z_pp_jam", "Z_Nc": "Z_Nc_jam"}


class PlotDataError(DeckrunError):
    """A run folder lacks a file, column or metadata a figure needs (exit status 2)."""

    exit_status = EXIT_DECK_ERROR


class MissingJammingReference(PlotDataError):
    """A figure needs the jammed state (phi_0, Z_0) and the run folder has none:
    run.json has no ``phi_jam`` (the run had no ``prepare jam``) and thermo.csv
    no finite ``eps``. The figure is skipped rather than drawn against a
    guessed reference (the first recorded phi of a run that never jammed)."""


class PlotWarning(UserWarning):
    """A figure was drawn but part of it failed (e.g. a model fit that ended at
    its parameter bound and is drawn as failed); the CLI prints these on stderr."""


@dataclass(frozen=True)
class CsvTable:
    """A CSV file read as float columns.

    Attributes: path; header (tuple of str); columns (name -> ndarray(shape=[rows]),
    float64, NaN where a cell is empty or not a number).
    """

    path: Path
    header: tuple
    columns: dict

    def has(self, name: str) -> bool:
        return name in self.columns

    def column(self, name: str, folder: Path | None = None) -> np.ndarray:
        """The column ``name``; PlotDataError naming the file when absent."""
        if name not in self.columns:
            where = _display(self.path, folder)
            hint = COLUMN_HINTS.get(name)
            raise PlotDataError(f"{where} has no column '{name}' (it has: {', '.join(self.header)})"
                                + (f"; {hint}" if hint else ""))
        return self.columns[name]

    @property
    def n_rows(self) -> int:
        return next(iter(self.columns.values())).size if self.columns else 0


@dataclass(frozen=True)
class TableStep:
    """One table compute file: its output step and its columns."""

    step: int
    table: CsvTable


def _display(path: Path, folder: Path | None) -> str:
    if folder is not None:
        return f"run folder '{folder}': {path.relative_to(folder) if path.is_relative_to(folder) else path}"
    return str(path)


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def read_csv_table(path) -> CsvTable:
    """Read a deckrun CSV (one header row, numeric cells) into float64 columns."""
    path = Path(path)
    with open(path, newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        rows = [r for r in reader if r]
    if not header:
        raise PlotDataError(f"{path} is empty (no header row)")
    header = tuple(h.strip() for h in header)
    data = np.full((len(rows), len(header)), np.nan)
    for i, row in enumerate(rows):
        for j, cell in enumerate(row[:len(header)]):
            data[i, j] = _number(cell)
    return CsvTable(path, header, {h: data[:, j] for j, h in enumerate(header)})


def _last_per_step(steps: np.ndarray, values: np.ndarray):
    """Keep the last row of each step (a resumed log may repeat steps), sorted by step."""
    keep = np.isfinite(steps)
    steps, values = steps[keep], values[keep]
    rev_steps = steps[::-1]
    uniq, first_in_rev = np.unique(rev_steps, return_index=True)
    return uniq, values[::-1][first_in_rev]


class RunData:
    """One run's output folder, read lazily.

    Parameters
    ----------
    folder : str or Path        the run's output folder
    label : str or None         legend label (overrides run.json's ``label``)
    meta : mapping or None      metadata overriding run.json (keys of :data:`META_KEYS`)
    phi_from : str              the packing fraction of every figure: "current" (the
                                thermo column ``phi``, current areas) or "initial"
                                (``phi_initial``, undeformed areas); :data:`PHI_COLUMNS`
    z_from : str                the coordination of every figure, a thermo column of
                                :data:`Z_COLUMNS`: "Z" (Z_0 run.json's ``Z_jam``: a wall
                                contact counted for its particle), "Z_pp" (``Z_pp_jam``:
                                particle pairs only) or "Z_Nc" (``Z_Nc_jam``)

    Attribute ``model_scatter`` (None unless set): the seed spread of the
    run's case (:class:`deckrun.plots.model_spread.SeedScatter`) that the
    compaction model's fit is judged against (deckrun.plots.macroscopic).
    """

    def __init__(self, folder, label: str | None = None, meta: Mapping | None = None,
                 phi_from: str = "current", z_from: str = "Z"):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise PlotDataError(f"run folder '{self.folder}' does not exist")
        if phi_from not in PHI_COLUMNS:
            raise PlotDataError(f"phi_from must be one of {', '.join(PHI_COLUMNS)}, got "
                                f"{phi_from!r}")
        self.phi_from = phi_from
        if z_from not in Z_COLUMNS:
            raise PlotDataError(f"z_from must be one of {', '.join(Z_COLUMNS)}, got {z_from!r}")
        self.z_from = z_from
        self.meta = self._read_meta()
        for key, value in (meta or {}).items():
            if value is not None:
                self.meta[META_ALIASES.get(key, key)] = value
        if label is not None:
            self.meta["label"] = label
        self._cache: dict[Path, CsvTable] = {}
        self.model_scatter = None

    # ------------------------------------------------------------ metadata

    def _read_meta(self) -> dict:
        path = self.folder / META_FILE
        if not path.exists():
            return {}
        try:
            raw = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise PlotDataError(f"run folder '{self.folder}': {META_FILE} is not valid JSON ({err})")
        if not isinstance(raw, dict):
            raise PlotDataError(f"run folder '{self.folder}': {META_FILE} must hold a JSON object")
        meta = {}
        for key, value in raw.items():
            key = META_ALIASES.get(key, key)
            if key in META_KEYS and value is not None:
                kind = META_KEYS[key][0]
                try:
                    meta[key] = kind(value)
                except (TypeError, ValueError):
                    raise PlotDataError(f"run folder '{self.folder}': {META_FILE} key '{key}' "
                                        f"must be {kind.__name__}, got {value!r}") from None
        return meta

    @property
    def label(self) -> str:
        """Legend label: run.json/--label, else the folder name (with mu when known)."""
        if "label" in self.meta:
            return str(self.meta["label"])
        name = self.folder.resolve().name
        return f"{name} ($\\mu$ = {self.mu:g})" if self.mu is not None else name

    @property
    def mu(self) -> float | None:
        """Friction coefficient, or None when unknown."""
        return float(self.meta["mu"]) if "mu" in self.meta else None

    @property
    def n_sides(self) -> int | None:
        """Sides of the particles (0 for disks), or None when unknown."""
        if "n_sides" in self.meta:
            return int(self.meta["n_sides"])
        if str(self.meta.get("shape", "")).lower() == "disk":
            return 0
        return None

    def require_n_sides(self, figure: str) -> int:
        n = self.n_sides
        if n is None:
            raise PlotDataError(f"run folder '{self.folder}': figure {figure} needs the particle "
                                f"shape: {META_FILE} has no 'n_sides' (0 for disks); pass --n-sides")
        return n

    @property
    def shape_name(self) -> str:
        """'disks', 'pentagons', 'n-gons' or 'particles' (unknown shape), for panel titles."""
        n = self.n_sides
        if n is None:
            return "particles"
        if n == 0:
            return "disks"
        return {3: "triangles", 4: "squares", 5: "pentagons", 6: "hexagons"}.get(n, f"{n}-gons")

    def _phi_jam_from_eps(self) -> float | None:
        """phi / exp(eps) (median over the rows), when thermo logs both and eps is
        finite somewhere (a run without a jammed state logs eps = NaN)."""
        if self._find("eps") is None or self._find("phi") is None:
            return None
        # eps = ln(phi / phi_0) with phi on current areas, whatever phi_from
        s_phi, phi = self._raw_column("phi")
        s_eps, eps = self._raw_column("eps")
        _, i_phi, i_eps = np.intersect1d(s_phi, s_eps, return_indices=True)
        phi, eps = phi[i_phi], eps[i_eps]
        ok = np.isfinite(phi) & np.isfinite(eps)
        return float(np.median(phi[ok] / np.exp(eps[ok]))) if ok.any() else None

    @property
    def has_jamming_reference(self) -> bool:
        """True when phi_0 is known: run.json / --phi-jam ``phi_jam``, or a finite
        ``eps`` column (eps = ln(phi/phi_0) of the run's own jammed state)."""
        return "phi_jam" in self.meta or self._phi_jam_from_eps() is not None

    def missing_jamming_reference(self, what: str = "the jammed state") -> MissingJammingReference:
        """The error of a figure that needs ``what`` from a run without a reference."""
        return MissingJammingReference(
            f"run folder '{self.folder}' has no jamming reference ({what}): {META_FILE} has "
            f"no phi_jam / Z_jam (the run had no 'prepare jam' stage) and {THERMO_FILE} no "
            f"finite eps; pass --phi-jam PHI_0 (and --z-jam Z_0) if you know them")

    @property
    def phi_jam(self) -> float:
        """phi_0: run.json / --phi-jam; else phi / exp(eps) from thermo.csv (exact
        when both are logged). MissingJammingReference otherwise: the first recorded
        phi is no jammed state when the run had no jamming stage."""
        if "phi_jam" in self.meta:
            return float(self.meta["phi_jam"])
        derived = self._phi_jam_from_eps()
        if derived is None:
            raise self.missing_jamming_reference("phi_0")
        return derived

    @property
    def z_jam(self) -> float:
        """Z_0: run.json / --z-jam, else Z at the first recorded step (the jammed
        state: only when the run has a jamming reference, see
        :attr:`has_jamming_reference`; MissingJammingReference otherwise).
        Of the coordination of :attr:`z_from`: ``Z_pp``'s from run.json's
        ``Z_pp_jam``, else its first recorded value (``Z_Nc`` alike)."""
        key = Z_COLUMNS[self.z_from]
        if key in self.meta:
            return float(self.meta[key])
        if not self.has_jamming_reference:
            raise self.missing_jamming_reference("Z_0")
        _, z = self.column("Z")
        finite = z[np.isfinite(z)]
        if finite.size == 0:
            raise PlotDataError(f"run folder '{self.folder}': column "
                                f"'{self.column_name('Z')}' holds no numbers")
        return float(finite[0])

    @property
    def young_modulus(self) -> float | None:
        return float(self.meta["E"]) if "E" in self.meta else None

    # ------------------------------------------------------------ scalar series

    def _read(self, path: Path) -> CsvTable:
        if path not in self._cache:
            self._cache[path] = read_csv_table(path)
        return self._cache[path]

    def scalar_files(self) -> list[Path]:
        """thermo.csv (when present), then every scalar compute log (``step`` first)."""
        files = []
        thermo = self.folder / THERMO_FILE
        if thermo.exists():
            files.append(thermo)
        for path in sorted(self.folder.glob("*.csv")):
            if path.name == THERMO_FILE or parse_step_file_name(path.name) is not None:
                continue
            try:
                header = self._read(path).header
            except (PlotDataError, OSError, UnicodeDecodeError):
                continue
            if header and header[0] == "step":
                files.append(path)
        return files

    def _find(self, name: str) -> CsvTable | None:
        for path in self.scalar_files():
            table = self._read(path)
            if table.has(name):
                return table
        return None

    def column_name(self, name: str) -> str:
        """The recorded column a figure's ``name`` reads: ``phi`` is the column of
        :attr:`phi_from` (:data:`PHI_COLUMNS`), ``Z`` the column of :attr:`z_from`
        (:data:`Z_COLUMNS`); every other name itself."""
        if name == "phi":
            return PHI_COLUMNS[self.phi_from]
        if name == "Z":
            return self.z_from
        return name

    def has_column(self, name: str) -> bool:
        return self._find(self.column_name(name)) is not None

    def _missing_column(self, name: str) -> PlotDataError:
        thermo = self.folder / THERMO_FILE
        others = [p.name for p in self.scalar_files() if p.name != THERMO_FILE]
        if thermo.exists():
            where = (f"no column '{name}' in {THERMO_FILE} (it has: "
                     f"{', '.join(self._read(thermo).header)})")
            where += f" nor in {', '.join(others)}" if others else ""
        else:
            where = f"no {THERMO_FILE}, so no column '{name}'"
            where += f" (not in {', '.join(others)} either)" if others else ""
        hint = COLUMN_HINTS.get(name)
        return PlotDataError(f"run folder '{self.folder}': {where}" + (f"; {hint}" if hint else ""))

    def column(self, name: str):
        """(steps, values) of a scalar column, sorted by step, one value per step.

        Returns two ndarray(shape=[n]) of float64. A file without ``step`` uses
        the row number as step. ``phi`` and ``Z`` are read from the columns of
        :attr:`phi_from` and :attr:`z_from` (:meth:`column_name`).
        """
        return self._raw_column(self.column_name(name))

    def _raw_column(self, name: str):
        """:meth:`column` of the recorded column ``name`` itself."""
        table = self._find(name)
        if table is None:
            raise self._missing_column(name)
        values = table.columns[name]
        steps = table.columns["step"] if table.has("step") else np.arange(values.size, dtype=float)
        return _last_per_step(steps, values)

    def pressure_over_e(self):
        """(steps, P/E): column PE, else P divided by E from the metadata."""
        if self.has_column("PE"):
            return self.column("PE")
        if self.has_column("P") and self.young_modulus:
            steps, p = self.column("P")
            return steps, p / self.young_modulus
        if self.has_column("P"):
            raise PlotDataError(f"run folder '{self.folder}': no column 'PE', and P cannot be "
                                f"scaled: {META_FILE} has no 'E'; pass --E or add PE to the "
                                f"thermo keywords")
        raise self._missing_column("PE")

    def series(self, x: str, y: str):
        """(x, y) on the steps where both are recorded, sorted by step.

        ``x`` and ``y`` are column names; the special name ``PE`` falls back to
        P/E (see :meth:`pressure_over_e`). Returns two ndarray(shape=[n]).
        """
        # y first: when both are missing, the error names the figure's own quantity
        sy, vy = self.pressure_over_e() if y == "PE" else self.column(y)
        sx, vx = self.pressure_over_e() if x == "PE" else self.column(x)
        common, ix, iy = np.intersect1d(sx, sy, return_indices=True)
        if common.size == 0:
            raise PlotDataError(f"run folder '{self.folder}': columns '{x}' and '{y}' share no "
                                f"output step")
        return vx[ix], vy[iy]

    def phi_at(self, steps) -> np.ndarray:
        """phi at output ``steps`` (ndarray(shape=[k])): exact where thermo has the
        step, linear in step between recorded steps; PlotDataError outside them."""
        s_phi, phi = self.column("phi")
        ok = np.isfinite(phi)
        s_phi, phi = s_phi[ok], phi[ok]
        steps = np.asarray(steps, dtype=np.float64)
        outside = (steps < s_phi.min()) | (steps > s_phi.max())
        if outside.any():
            bad = int(steps[outside][0])
            raise PlotDataError(f"run folder '{self.folder}': step {bad} lies outside the steps "
                                f"with a recorded phi ({int(s_phi.min())}..{int(s_phi.max())})")
        return np.interp(steps, s_phi, phi)

    # ------------------------------------------------------------ table computes

    def tables(self, name: str, style: str, required=()) -> list[TableStep]:
        """Every ``NAME_NNNNNN.csv`` table file of compute ``name``, sorted by step.

        ``name`` may include a sub-folder of the run folder (``out/fpdf``);
        ``style`` is the compute style that writes them (for the error
        message); ``required`` column names are checked in every file.
        """
        stem = Path(name)
        folder = self.folder / stem.parent
        found = []
        if folder.is_dir():
            for path in folder.glob(f"{stem.name}_*.csv"):
                parsed = parse_step_file_name(path.name)
                if parsed is not None and parsed[0] == stem.name:
                    found.append(TableStep(parsed[1], self._read(path)))
        if not found:
            raise PlotDataError(
                f"run folder '{self.folder}': no table files {name}_NNNNNN.csv; record them "
                f"with 'compute {stem.name} {style}' in the deck (one file per output step), "
                f"or pass --table ID when the {style} compute has another ID")
        found.sort(key=lambda t: t.step)
        for item in found:
            for column in required:
                item.table.column(column, self.folder)
        return found


def load_runs(run_dirs, labels=None, meta=None, phi_from: str = "current",
              z_from: str = "Z") -> list[RunData]:
    """RunData for each folder.

    ``labels``: None or one label per folder. ``meta``: None, one mapping for
    every run, or a sequence of mappings (one per run) overriding run.json.
    ``phi_from``, ``z_from``: the packing fraction ("current" or "initial") and the
    coordination ("Z", "Z_pp" or "Z_Nc") of every run (:class:`RunData`).
    """
    run_dirs = [Path(d) for d in run_dirs]
    if not run_dirs:
        raise PlotDataError("give at least one run folder")
    if labels is not None and len(labels) != len(run_dirs):
        raise PlotDataError(f"{len(labels)} labels for {len(run_dirs)} run folders; "
                            f"give one --label per run folder")
    if meta is None or isinstance(meta, Mapping):
        metas = [meta] * len(run_dirs)
    else:
        metas = list(meta)
        if len(metas) != len(run_dirs):
            raise PlotDataError(f"{len(metas)} metadata sets for {len(run_dirs)} run folders")
    return [RunData(d, None if labels is None else labels[k], metas[k], phi_from, z_from)
            for k, d in enumerate(run_dirs)]


def select_tables(run: RunData, tables: list[TableStep], steps=None, phi=None,
                  max_curves: int = 5) -> list[TableStep]:
    """The table files to draw, in step order.

    ``steps``: the output steps wanted (each must have a file); else ``phi``:
    for each target packing fraction the file whose step has the nearest
    recorded phi; else every file when there are at most ``max_curves``, or
    ``max_curves`` of them evenly spaced in step order (first and last kept).
    """
    if steps is not None:
        by_step = {t.step: t for t in tables}
        missing = [int(s) for s in steps if int(s) not in by_step]
        if missing:
            name = parse_step_file_name(tables[0].table.path.name)[0]
            raise PlotDataError(f"run folder '{run.folder}': no table file "
                                f"{step_file_name(name, missing[0])} for step {missing[0]} (steps with a "
                                f"file: {', '.join(str(t.step) for t in tables)})")
        return sorted({int(s): by_step[int(s)] for s in steps}.values(), key=lambda t: t.step)
    if phi is not None:
        phis = run.phi_at([t.step for t in tables])
        chosen = sorted({int(np.argmin(np.abs(phis - float(p)))) for p in phi})
        return [tables[i] for i in chosen]
    if len(tables) <= max_curves:
        return list(tables)
    chosen = sorted(set(np.linspace(0, len(tables) - 1, int(max_curves)).round().astype(int)))
    return [tables[i] for i in chosen]
