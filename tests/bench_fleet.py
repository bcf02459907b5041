"""Benchmark of ``hrg fleet``: 64 small simulated campaigns, LocalCluster of 2 workers vs serial.

    python tests/bench_fleet.py [--instruments 16] [--campaigns 4] [--workers 2] [--duration 60]

Each campaign is 2 runs of ``--duration`` s at 100 Hz (60 s: 12 000 samples, about a second of
diagnosis).  A fleet's campaigns are hours long; at 10 s per run (0.3 s of diagnosis each) the
fixed cost of a fleet run (cluster start-up, the summary and its plots, about 2 s) is a tenth of
the whole and the ratio measures it rather than the throughput.

Prints, in one process: the serial time (``fleet.diagnose_campaign`` on each campaign in turn,
after one warm-up campaign so imports are not counted against it), the fleet time
(``fleet.run_fleet`` with a LocalCluster: cluster start-up, the workers' first imports, the
tasks, writing every JSON, done-marker and the summary), the throughput ratio serial / fleet
(target >= 1.7 on 2 cores), whether every JSON is byte-identical to the serial one, the
per-campaign cost, and Dask's overhead per task (no-op tasks returning a payload the size of a
campaign's JSON, through the same cluster).  On a machine shared with other jobs the times are
upper bounds and the ratio is a lower bound of what 2 free cores give.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from hrg_symbolic.fleet import (diagnose_campaign, find_campaigns, run_fleet,  # noqa: E402
                                simulate_fleet)


def _payload(nbytes):
    return "x" * nbytes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instruments", type=int, default=16)
    ap.add_argument("--campaigns", type=int, default=4, help="campaigns per instrument")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per run (2 runs, 100 Hz)")
    ap.add_argument("--noop-tasks", type=int, default=2000)
    args = ap.parse_args(argv)

    import dask
    from distributed import Client, LocalCluster

    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-fleet-") as tmp:
        root = os.path.join(tmp, "lab")
        t0 = time.perf_counter()
        simulate_fleet(root, args.instruments, args.campaigns, seed=18, duration=args.duration)
        camps = find_campaigns([root])
        print(f"{len(camps)} campaigns ({args.instruments} instruments x {args.campaigns}), "
              f"2 runs x {args.duration:g} s x 100 Hz each; simulated in "
              f"{time.perf_counter() - t0:.1f} s; load average {load:.1f} on "
              f"{os.cpu_count()} CPUs")

        diagnose_campaign(camps[0].files)                       # warm-up: imports
        serial, costs, samples = {}, [], []
        cpu0 = time.process_time()
        t0 = time.perf_counter()
        for c in camps:
            t = time.perf_counter()
            r = diagnose_campaign(c.files)
            costs.append(time.perf_counter() - t)
            samples.append(r["n_samples"])
            serial[c.label] = r["json"]
        t_serial = time.perf_counter() - t0
        cpu_serial = time.process_time() - cpu0

        out = os.path.join(tmp, "out")
        t0 = time.perf_counter()
        with dask.config.set({"distributed.worker.profile.enabled": False}):   # as run_fleet
            cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None, silence_logs=50)
        client = Client(cluster)
        t_start = time.perf_counter() - t0
        wcpu0 = client.run(time.process_time)
        mcpu0 = time.process_time()
        res = run_fleet([root], out, client=client, progress=False)
        t_fleet = time.perf_counter() - t0
        wcpu1 = client.run(time.process_time)
        cpu_fleet = sum(wcpu1[w] - wcpu0[w] for w in wcpu0 if w in wcpu1)
        cpu_client = time.process_time() - mcpu0
        cpu_tasks = 0.0
        for c in camps:
            with open(os.path.join(out, "campaigns", c.key + ".done"), encoding="utf-8") as fh:
                cpu_tasks += json.load(fh)["cpu_seconds"]
        restarted = set(wcpu0) != set(wcpu1)
        identical = len(res.computed) == len(camps) and not res.errors and all(
            open(os.path.join(out, "campaigns", c.key + ".json"), encoding="utf-8").read()
            == serial[c.label] for c in camps)

        # Dask's own cost per task: no-op tasks with a campaign-sized result
        size = int(statistics.median(len(s) for s in serial.values()))
        client.submit(_payload, 1, pure=False).result()
        t0 = time.perf_counter()
        futs = client.map(_payload, [size] * args.noop_tasks, pure=False)
        client.gather(futs)
        t_noop = time.perf_counter() - t0
        del futs
        lat = []
        for _ in range(30):
            t = time.perf_counter()
            client.submit(_payload, size, pure=False).result()
            lat.append(time.perf_counter() - t)
        load_end = os.getloadavg()[0]
        client.close()
        cluster.close()

    n = len(camps)
    per = statistics.median(costs)
    print(f"serial:  {t_serial:7.2f} s   ({n} campaigns, median {per:.3f} s per campaign, "
          f"mean {t_serial / n:.3f} s, {statistics.median(samples):.0f} samples each: "
          f"{1e6 * t_serial / sum(samples):.0f} us per sample)")
    print(f"fleet:   {t_fleet:7.2f} s   (LocalCluster of {args.workers}: start {t_start:.2f} s, "
          f"tasks and results {res.timings.get('compute', float('nan')):.2f} s, summary and plots "
          f"{res.timings['total'] - res.timings['run']:.2f} s)")
    print(f"throughput ratio serial / fleet: {t_serial / t_fleet:.2f}x (target >= 1.7 on 2 cores); "
          f"without cluster start-up: {t_serial / (t_fleet - t_start):.2f}x")
    print(f"CPU actually granted: serial {cpu_serial:.1f} CPU-s in {t_serial:.1f} s = "
          f"{cpu_serial / t_serial:.2f} cores; fleet workers {cpu_fleet:.1f} CPU-s (+ client "
          f"{cpu_client:.1f}) in {t_fleet - t_start:.1f} s = {(cpu_fleet + cpu_client) / (t_fleet - t_start):.2f} cores"
          f"{' (a worker restarted: its CPU is missing)' if restarted else ''}")
    print(f"CPU per campaign: serial {cpu_serial / n:.3f} s; fleet: the tasks' own threads "
          f"{cpu_tasks / n:.3f} s, all worker and client threads {(cpu_fleet + cpu_client) / n:.3f} s")
    print(f"projected on 2 free cores (CPU time as measured, start-up {t_start:.1f} s as measured): "
          f"{cpu_serial / (t_start + (cpu_fleet + cpu_client) / 2):.2f}x -- a projection, not a measurement")
    print(f"results identical to serial diagnose (byte for byte, {n} JSONs): {identical}")
    print(f"dask overhead: {args.noop_tasks} no-op tasks returning {size} bytes in {t_noop:.2f} s "
          f"= {1e3 * t_noop / args.noop_tasks:.2f} ms per task of wall time "
          f"({1e3 * t_noop * args.workers / args.noop_tasks:.2f} worker-ms per task); "
          f"one task's round trip median {1e3 * statistics.median(lat):.1f} ms")
    print(f"overhead / per-campaign cost: {t_noop * args.workers / args.noop_tasks / per:.4f}")
    print(f"load average at the end {load_end:.1f} (figures under load are upper bounds)")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
