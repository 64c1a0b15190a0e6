"""``deckrun sweep``: one deck over many cases, executed on dask.distributed.

    deckrun sweep DECK -var mu 0 0.1 0.2 -var shape disk pentagon [--table FILE]
                  [-o OUTROOT] [--scheduler ADDRESS] [--workers N] [--threads T]

Cases are the cartesian product of the ``-var`` values and/or the rows of
a table file (:mod:`deckrun.sweep.cases`); each runs ``deckrun DECK -var
... -o OUTROOT/CASE --resume`` on a worker (:mod:`deckrun.sweep.runner`);
``OUTROOT/summary.csv`` gathers the results. docs/sweep.md has the details
and a dask-jobqueue (SLURM/PBS) recipe. Python use::

    from deckrun.sweep import build_cases, run_sweep
    cases = build_cases({"mu": ["0", "0.4"], "shape": ["disk", "pentagon"]})
    result = run_sweep("decks/in.pentagons", cases, "runs/study", client=client)
"""

from deckrun.sweep.cases import Case, build_cases, parse_var_options, read_table
from deckrun.sweep.runner import (SweepResult, plan_workers, run_case, run_sweep,
                                  thread_environment, write_summary)

__all__ = ["Case", "SweepResult", "build_cases", "parse_var_options", "plan_workers", "read_table",
           "run_case", "run_sweep", "thread_environment", "write_summary"]
