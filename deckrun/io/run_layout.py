"""What a run folder holds: file names and the keys of ``run.json``.

One place for the names the writers (:mod:`deckrun.driver`, :mod:`deckrun.io`)
use and the readers (:mod:`deckrun.plots`) look for:

* ``thermo.csv`` (:data:`THERMO_FILE`) -- one row per thermo output;
* ``run.json`` (:data:`RUN_INFO_FILE`) -- what a later reader needs to know
  about the run; its keys, types and meanings are :data:`RUN_INFO_KEYS`;
* ``ID.csv`` (:func:`scalar_file_name`) -- a scalar compute, one row per
  output step; ``ID_000123.csv`` (:func:`step_file_name`) -- a table compute
  at step 123; ``STEM_000123.vtu`` / ``.vtp`` -- one file of a dump series
  ``STEM.pvd``; steps are zero-padded to :data:`STEP_DIGITS` digits;
* ``last_good_*.vtu`` (:data:`LAST_GOOD_STEM`) -- the particles at the last
  good state, written before a numerical failure is reported;
* ``checkpoint.json`` (:data:`CHECKPOINT_INDEX_FILE`) -- the index of the
  run's checkpoints (``deckrun.io.checkpoint``);
* ``log.deckrun`` (:data:`LOG_FILE`) -- the default log of the command line;
* ``deckrun.lock`` (:data:`LOCK_FILE`) -- while a run writes into the folder,
  its pid, host and command (``deckrun.io.run_lock``: one run per folder).

A ``deckrun sweep`` folder (:mod:`deckrun.sweep.runner` writes it,
:mod:`deckrun.plots.report` reads it) holds ``sweep.json``
(:data:`SWEEP_FILE`, the sweep's cases and settings) and ``summary.csv``
(:data:`SUMMARY_FILE`, one row per case, written at the end); each case
folder also holds ``done.json`` / ``failed.json`` (:data:`DONE_FILE`,
:data:`FAILED_FILE`, the case's outcome), ``stdout.log`` / ``stderr.log``
(:data:`STDOUT_FILE`, :data:`STDERR_FILE`, the case process's streams) and
``progress.json`` (:data:`PROGRESS_FILE`, its fraction done and ETA, while
it runs).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

THERMO_FILE = "thermo.csv"
RUN_INFO_FILE = "run.json"
LOG_FILE = "log.deckrun"
LAST_GOOD_STEM = "last_good"
CHECKPOINT_INDEX_FILE = "checkpoint.json"
LOCK_FILE = "deckrun.lock"
#: environment variable naming the file where a run writes its progress
#: (fraction, ETA) as JSON; ``deckrun sweep`` sets it to CASE/progress.json
PROGRESS_FILE_VARIABLE = "DECKRUN_PROGRESS_FILE"
#: environment variable naming the file that says how many numba threads a
#: run may use (an integer, read every few seconds); ``deckrun sweep`` sets
#: it to CASE/threads and raises it when cores fall idle
THREADS_FILE_VARIABLE = "DECKRUN_THREADS_FILE"
# a sweep folder and its case folders
SWEEP_FILE = "sweep.json"
SUMMARY_FILE = "summary.csv"
DONE_FILE = "done.json"
FAILED_FILE = "failed.json"
STDOUT_FILE = "stdout.log"
STDERR_FILE = "stderr.log"
#: each running case's own progress (fraction, ETA), read for the sweep's ETA
PROGRESS_FILE = "progress.json"
#: each running case's share of the cores (numba threads), written by the sweep
THREADS_FILE = "threads"
STEP_DIGITS = 6

#: ``STEM_NNNNNN.EXT`` of a per-step file; groups ``stem``, ``step``, ``ext``.
STEP_FILE_RE = re.compile(r"^(?P<stem>.+)_(?P<step>\d+)\.(?P<ext>[A-Za-z0-9]+)$")


def step_file_name(stem: str, step: int, suffix: str = ".csv") -> str:
    """``STEM_000123.csv``: the file of output step ``step`` of a series
    (``suffix`` ".csv" for table computes, ".vtu"/".vtp" for dumps)."""
    return f"{stem}_{int(step):0{STEP_DIGITS}d}{suffix}"


def scalar_file_name(stem: str) -> str:
    """``STEM.csv``: the one file of a scalar compute."""
    return f"{stem}.csv"


def parse_step_file_name(name: str, suffix: str = ".csv"):
    """(stem, step) of a per-step file name with ``suffix``, else None."""
    m = STEP_FILE_RE.match(name)
    if m is None or f".{m.group('ext')}" != suffix:
        return None
    return m.group("stem"), int(m.group("step"))


@dataclass(frozen=True)
class RunInfoKey:
    """One ``run.json`` key: JSON type(s) of its value, units, meaning."""

    types: tuple
    units: str
    doc: str


_NUM = (int, float)

#: Every ``run.json`` key (written by the run, or added by hand for the
#: plots, e.g. ``label``): name -> RunInfoKey. A value may also be null.
RUN_INFO_KEYS: dict[str, RunInfoKey] = {
    "deck": RunInfoKey((str,), "", "absolute path of the deck"),
    "sha256": RunInfoKey((str,), "", "SHA-256 of the deck text"),
    "variables": RunInfoKey((dict,), "", "the -var values given on the command line"),
    "label": RunInfoKey((str,), "", "legend label of the run (default: the folder name, "
                                    "with mu when known)"),
    "shape": RunInfoKey((str,), "", '"disk", "polygon", "mesh" (a shape read by mesh read) '
                                    'or "mixed"'),
    "n_sides": RunInfoKey((int,), "", "sides of the polygons, 0 for disks (the shape factor "
                                      "c(n_s) of the models)"),
    "n_particles": RunInfoKey((int,), "", "number of particles"),
    "mu": RunInfoKey(_NUM, "", "inter-particle friction coefficient"),
    "mu_wall": RunInfoKey(_NUM, "", "particle-wall friction coefficient"),
    "E": RunInfoKey(_NUM, "Pa", "Young modulus of the soft material (P/E)"),
    "phi_jam": RunInfoKey(_NUM, "", "packing fraction phi_0 of the jammed state"),
    "Z_jam": RunInfoKey(_NUM, "", "coordination Z_0 at jamming, (2 N_pp + N_pw) / N_p over "
                                  "non-rattlers: a wall contact counts for its particle"),
    "Z_pp_jam": RunInfoKey(_NUM, "", "particle-particle coordination at jamming, 2 N_pp / N_p "
                                     "over non-rattlers (wall contacts left out)"),
    "Z_Nc_jam": RunInfoKey(_NUM, "", "coordination at jamming 2 N_c / N_p, N_c = N_pp + N_pw "
                                     "every contact (a wall contact counted twice)"),
    "L0": RunInfoKey(_NUM, "m", "box size at jamming"),
    "stress": RunInfoKey(_NUM, "Pa", "stress S of the jamming preparation"),
    "compression_speed": RunInfoKey(_NUM, "m/s", "wall speed of the compression"),
    "integrator": RunInfoKey((str,), "", 'time integrator of the run: "moreau_jean" or '
                                         '"quasistatic"'),
    "strain_step": RunInfoKey(_NUM, "", "quasi-static load increment: box strain per step"),
    "seed": RunInfoKey((int,), "", "seed of every random choice"),
    "formulation": RunInfoKey((str,), "", "element formulation of the soft particles"),
    "triangles": RunInfoKey((int,), "", "target triangles per particle mesh"),
    "fidelity": RunInfoKey((str,), "", 'the fidelity preset ("fast", "paper", "accurate"); '
                                       "null: none named"),
    "nlgs_tol": RunInfoKey(_NUM, "", "NLGS convergence tolerance of the run"),
    "nlgs_anderson": RunInfoKey((int,), "", "NLGS Anderson memory (0: plain NLGS)"),
    "jam_nlgs_anderson": RunInfoKey((int,), "", "NLGS Anderson memory of the rigid preparation "
                                                "(prepare jam ... anderson); null: no preparation, or "
                                                "one restarted from before it was recorded"),
    "versions": RunInfoKey((dict,), "", "versions of deckrun, numpy, numba, python"),
    "shear": RunInfoKey((dict,), "", "the biaxial shear (shear biaxial; null: none): "
                                     "lateral_stress Pa, axial_speed m/s, inertial, box0 m, the "
                                     "last eps_a and the residual-state test's verdict "
                                     "(residual: reached, window, its ends and samples, the "
                                     "tolerances, q_p and phi mean, std and trend, reason)"),
}


def run_info_record(values: Mapping) -> dict:
    """The ``run.json`` object of ``values``: keys in :data:`RUN_INFO_KEYS`
    order; ValueError naming a key that is not declared there."""
    unknown = [k for k in values if k not in RUN_INFO_KEYS]
    if unknown:
        raise ValueError(f"run.json key(s) {', '.join(map(repr, unknown))} not declared in "
                         f"deckrun.io.run_layout.RUN_INFO_KEYS")
    return {k: values[k] for k in RUN_INFO_KEYS if k in values}


def write_run_info(folder, values: Mapping) -> Path:
    """Write ``FOLDER/run.json`` atomically (JSON, indented; numpy numbers as
    floats); returns its path. Keys as :func:`run_info_record`."""
    from deckrun.io.atomic import atomic_open

    path = Path(folder) / RUN_INFO_FILE
    record = run_info_record(values)
    with atomic_open(path) as handle:
        json.dump(record, handle, indent=2, default=float)
    return path


__all__ = ["CHECKPOINT_INDEX_FILE", "LAST_GOOD_STEM", "LOG_FILE", "PROGRESS_FILE_VARIABLE", "RUN_INFO_FILE",
           "THREADS_FILE", "THREADS_FILE_VARIABLE", "RUN_INFO_KEYS", "RunInfoKey",
           "STEP_DIGITS", "STEP_FILE_RE", "THERMO_FILE", "parse_step_file_name",
           "run_info_record", "scalar_file_name", "step_file_name", "write_run_info"]
