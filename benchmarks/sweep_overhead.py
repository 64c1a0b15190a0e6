"""What an idle dask LocalCluster (its scheduler and 2 worker processes, as
``deckrun sweep`` starts on 2 cores) costs in CPU, with dask's default
settings and with ``deckrun.sweep.runner.QUIET_CLUSTER``: the CPU time of
the processes over 20 s, in % of one core. The sweep's cases only wait on
a deckrun subprocess, so whatever the cluster uses is taken from them.

    python benchmarks/sweep_overhead.py
"""

from __future__ import annotations

import logging
import os
import time

import dask
import psutil                     # a dependency of distributed
from distributed import Client, LocalCluster

SETTLE_S = 3.0
MEASURE_S = 20.0


def idle_cpu_fraction(config: dict) -> float:
    """CPU seconds per second used by this process and its children (the
    scheduler runs here, the workers are child processes) while idle."""
    with dask.config.set(config):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
        try:
            time.sleep(SETTLE_S)
            me = psutil.Process(os.getpid())
            procs = [me] + me.children(recursive=True)
            before = [p.cpu_times() for p in procs]
            t0 = time.time()
            time.sleep(MEASURE_S)
            after = [p.cpu_times() for p in procs]
            wall = time.time() - t0
        finally:
            client.close()
            cluster.close()
    used = sum((b.user + b.system) - (a.user + a.system) for a, b in zip(before, after))
    return used / wall


def main():
    from deckrun.sweep.runner import QUIET_CLUSTER

    print(f"dask defaults : {100 * idle_cpu_fraction({}):.1f} % of one core")
    print(f"QUIET_CLUSTER : {100 * idle_cpu_fraction(QUIET_CLUSTER):.1f} % of one core")


if __name__ == "__main__":
    main()
