"""What an idle dask LocalCluster (its scheduler and 2 worker processes, as
``deckrun sweep`` starts on 2 cores) costs in CPU, with dask's default
settings and with ``deckrun.sweep.runner.QUIET_CLUSTER``: the CPU time of
the processes over 20 s, in % of one core.

    python benchmarks/sweep_overhead.py
"""
import time, psutil, os, logging
import dask
from distributed import Client, LocalCluster

def measure(cfg):
    with dask.config.set(cfg):
        cl = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR)
        c = Client(cl)
        time.sleep(3)
        procs = [psutil.Process(os.getpid())] + psutil.Process(os.getpid()).children(recursive=True)
        t0 = [p.cpu_times() for p in procs]; w0 = time.time()
        time.sleep(20)
        t1 = [p.cpu_times() for p in procs]; w1 = time.time()
        used = sum((b.user + b.system) - (a.user + a.system) for a, b in zip(t0, t1))
        c.close(); cl.close()
        return used / (w1 - w0)

if __name__ == "__main__":
    from deckrun.sweep.runner import QUIET_CLUSTER
    print("default config: %.1f %% of a core" % (100 * measure({})))
    print("QUIET_CLUSTER : %.1f %% of a core" % (100 * measure(QUIET_CLUSTER)))
