"""Milliseconds per empty or invalid campaign in ``hrg fleet`` (refused on the client).

    python tests/bench_fleet_bad.py [--n 200]

Writes ``n`` (and 2 n) campaign folders, each one small recording the loader
refuses (only metadata, a header without rows, a bad cell, no table_rate), runs
``fleet.run_fleet`` over them (no cluster is started: every campaign is refused
before submission) and prints the wall time per campaign, the time per campaign
of the triage alone, and the marginal time per campaign (2 n against n: fixed
costs such as the summary plots cancel).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from hrg_symbolic.fleet import run_fleet  # noqa: E402
from test_fleet_state import make_bad_fleet  # noqa: E402


def once(n):
    with tempfile.TemporaryDirectory(prefix="hrg-fleet-bad-") as d:
        make_bad_fleet(Path(d) / "bad", n)
        t0 = time.perf_counter()
        res = run_fleet([Path(d) / "bad"], Path(d) / "out", scheduler="tcp://127.0.0.1:9",
                        progress=False)
        wall = time.perf_counter() - t0
    assert len(res.errors) == n and not res.computed
    return wall, res.timings["triage"]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=200)
    args = ap.parse_args(argv)
    n = args.n
    once(4)                                  # imports and caches warmed
    w1, t1 = once(n)
    w2, t2 = once(2 * n)
    print(f"{n} bad campaigns: {1000 * w1 / n:.2f} ms per campaign (wall, summary included), "
          f"triage {1000 * t1 / n:.2f} ms per campaign")
    print(f"{2 * n} bad campaigns: {1000 * w2 / (2 * n):.2f} ms per campaign (wall), "
          f"triage {1000 * t2 / (2 * n):.2f} ms per campaign")
    print(f"marginal: {1000 * (w2 - w1) / n:.2f} ms per campaign")
    return 0 if w1 / n <= 0.010 else 1


if __name__ == "__main__":
    sys.exit(main())
