"""All five example campaigns through every format: bit-exact round trips, and ``hrg fit
--json`` identical from every format (run by hand: ``python tests/bench_formats.py``).

For each campaign of ``shared/recordings`` and each format (CSV, HDF5, MATLAB v5, v7.3,
Parquet): ``hrg convert`` the campaign (which itself reads every file back), compare every
run with ``formats.same_recording`` (float64 bits, metadata, gaps), then run ``hrg fit --json``
on the converted campaign and compare its parameters, standard errors and per-run rates with
the CSV original's, exactly.  Prints one line per campaign and format, the times, and exits 1
on any difference.
"""
import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from hrg_symbolic.cli import main  # noqa: E402
from hrg_symbolic.formats import FORMATS, same_recording  # noqa: E402
from hrg_symbolic.recording import load_campaign  # noqa: E402


def fit_json(path):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(["fit", str(path), "--json", "--quiet"])
    doc = json.loads(out.getvalue())
    return rc, {"params": doc["params"], "stderr": doc["stderr"],
                "rates": [r["rate"] for r in doc["runs"]]}


def main_(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recordings", default=None, help="default: ../shared/recordings beside "
                    "the repository")
    args = ap.parse_args(argv)
    root = args.recordings or os.path.join(HERE, "..", "..", "shared", "recordings")
    failures = 0
    with tempfile.TemporaryDirectory(prefix="hrg-bench-formats-") as tmp:
        for case in sorted(d for d in os.listdir(root) if d.startswith("example-")):
            src = os.path.join(root, case)
            recs = load_campaign(src)
            t0 = time.perf_counter()
            rc0, reference = fit_json(src)
            t_ref = time.perf_counter() - t0
            for fmt in FORMATS:
                out = os.path.join(tmp, f"{case}-{fmt.replace('.', '')}")
                t0 = time.perf_counter()
                with contextlib.redirect_stdout(io.StringIO()):
                    rc = main(["convert", src, out, "--to", fmt, "--quiet"])
                t_conv = time.perf_counter() - t0
                back = load_campaign(out)
                exact = rc == 0 and len(back) == len(recs) and all(
                    same_recording(a, b) for a, b in zip(recs, back))
                rc1, doc = fit_json(out)
                same_fit = rc1 == rc0 and doc == reference
                failures += (not exact) + (not same_fit)
                print(f"{case:10s} {fmt:8s} runs {len(back)}  bit-exact {exact}  fit --json "
                      f"identical {same_fit}  (convert {t_conv:.1f} s, fit {t_ref:.1f} s from CSV)",
                      flush=True)
    print("all identical" if not failures else f"{failures} difference(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main_())
