"""Golden outputs of the data side: ``hrg fit``, ``hrg diagnose`` and ``hrg compensate``
on fixed-seed simulated campaigns and the shared example campaigns, byte for byte.

A script, not a pytest test: a change that should move no bit (a module moved, a
duplicate merged) is checked by recording the outputs of the tree before it and
comparing the tree after it::

    python tests/golden.py --record REFDIR      # the tree before the change
    python tests/golden.py --compare REFDIR     # the tree after it: exit 1 on any difference

Every campaign runs in a scratch folder under its own relative name, so no absolute
path reaches an output.  What is compared, per campaign: the simulated recordings
(``hrg simulate``), each command's standard output and error and exit status, the
``--json`` documents, the report text and the figures of ``--report``, and the
compensation file.  The figures are PNG files of matplotlib's Agg backend, which
writes no date into a PNG (only a ``Software`` key naming the matplotlib version), so
two runs of one tree give the same bytes; the comparison therefore needs no
normalisation, and the script writes the environment (Python, NumPy, SciPy,
matplotlib versions) into ``MANIFEST.txt`` so a difference from a changed library
is told apart from a changed tree.

The shared examples are looked for in ``shared/recordings`` beside the repository or
one of its parents (``--recordings DIR`` names another folder); without them the
simulated campaigns alone are run.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# name -> hrg simulate arguments; short runs at a low rate so the script stays a few minutes
SIMULATED = {
    "sim-base": ["--rates", "4,8,16", "--duration", "20", "--sample-rate", "50", "--seed", "11"],
    "sim-channels": ["--rates", "-8,8,16", "--duration", "20", "--sample-rate", "50", "--seed", "12",
                     "--channels"],
    "sim-skew": ["--rates", "4,8,16", "--duration", "25", "--sample-rate", "50", "--seed", "13",
                 "--effect", "channel_skew:eps=0.01"],
    "sim-gyro-noise": ["--rates", "-8,4,16", "--duration", "20", "--sample-rate", "50", "--seed", "14",
                       "--channels", "--noise", "arw=0.01deg/sqrt(h),bias_instability=0.05deg/h"],
    "sim-ripple": ["--rates", "8,16,32", "--duration", "20", "--sample-rate", "50", "--seed", "15",
                   "--effect", "rate_ripple:a_rel=0.002"],
    "sim-damping": ["--rates", "4,8,16", "--duration", "20", "--sample-rate", "50", "--seed", "16",
                    "--theta", "--dpsi-lsb", "1e-6", "--effect", "damping_anisotropy:b=2e-4"],
}


def find_recordings() -> Path | None:
    """``shared/recordings`` beside the repository or one of its parents, if there."""
    for parent in REPO.parents:
        candidate = parent / "shared" / "recordings"
        if candidate.is_dir():
            return candidate
    return None


def hrg(args: list[str], cwd: Path, out: Path, label: str) -> None:
    """Run ``hrg ARGS`` in CWD; its stdout, stderr and exit status go to OUT/LABEL.*."""
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONHASHSEED="0")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    done = subprocess.run([sys.executable, "-m", "hrg_symbolic.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True)
    (out / f"{label}.stdout").write_text(done.stdout)
    (out / f"{label}.stderr").write_text(done.stderr)
    (out / f"{label}.status").write_text(f"{done.returncode}\n")


def run_campaign(name: str, source: Path | None, dest: Path) -> str:
    """All outputs of one campaign into DEST/NAME (recorded from a scratch folder)."""
    out = dest / name
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    with tempfile.TemporaryDirectory(prefix="golden-") as scratch:
        work = Path(scratch)
        if source is None:
            hrg(["simulate", "--out", name, *SIMULATED[name]], work, out, "simulate")
            shutil.copytree(work / name, out / "recording")
        else:
            shutil.copytree(source, work / name)
        hrg(["fit", name, "--json", "fit.json", "--report", "fit_report", "--quiet"], work, out, "fit")
        hrg(["diagnose", name, "--json", "diagnose.json", "--report", "diagnose_report", "--quiet"],
            work, out, "diagnose")
        hrg(["compensate", name, "--out", "compensation.json", "--quiet"], work, out, "compensate")
        hrg(["compensate", name, "--fit-only", "--format", "c", "--out", "compensation.h", "--quiet"],
            work, out, "compensate_c")
        for produced in ["fit.json", "diagnose.json", "compensation.json", "compensation.h",
                         "fit_report", "diagnose_report"]:
            path = work / produced
            if path.is_dir():
                shutil.copytree(path, out / produced)
            elif path.exists():
                shutil.copy2(path, out / produced)
    return name


def campaigns(recordings: Path | None) -> dict[str, Path | None]:
    """Campaign name -> source folder (None: simulated here)."""
    found: dict[str, Path | None] = dict.fromkeys(SIMULATED)
    if recordings is not None:
        for folder in sorted(recordings.glob("example-*")):
            if folder.is_dir():
                found[folder.name] = folder
    return found


def digest(folder: Path) -> dict[str, tuple[int, str]]:
    """Relative path -> (size, sha256) of every file under FOLDER but the manifest."""
    table = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.name != "MANIFEST.txt":
            data = path.read_bytes()
            table[path.relative_to(folder).as_posix()] = (len(data), hashlib.sha256(data).hexdigest())
    return table


def environment() -> str:
    import matplotlib
    import numpy
    import scipy
    return (f"python {sys.version.split()[0]}\nnumpy {numpy.__version__}\nscipy {scipy.__version__}\n"
            f"matplotlib {matplotlib.__version__}\n")


def produce(dest: Path, recordings: Path | None, jobs: int) -> list[str]:
    dest.mkdir(parents=True, exist_ok=True)
    todo = campaigns(recordings)
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        names = [f.result() for f in [pool.submit(run_campaign, n, s, dest) for n, s in todo.items()]]
    table = digest(dest)
    lines = [f"{size} {sha} {rel}" for rel, (size, sha) in table.items()]
    (dest / "MANIFEST.txt").write_text(environment() + "\n".join(lines) + "\n")
    return names


def compare(reference: Path, produced: Path) -> int:
    """Print the differences; 0 if every file is byte-identical and none is missing or extra."""
    want, got = digest(reference), digest(produced)
    missing = sorted(set(want) - set(got))
    extra = sorted(set(got) - set(want))
    changed = sorted(rel for rel in set(want) & set(got) if want[rel] != got[rel])
    for rel in missing:
        print(f"missing: {rel}")
    for rel in extra:
        print(f"extra: {rel}")
    for rel in changed:
        print(f"differs: {rel}")
    same = len(set(want) & set(got)) - len(changed)
    names = sorted({rel.split("/", 1)[0] for rel in want})
    total = sum(size for rel, (size, _) in got.items() if rel in want and want[rel] == got[rel])
    print(f"{len(names)} campaigns, {len(want)} reference files: {same} byte-identical ({total} bytes), "
          f"{len(changed)} differ, {len(missing)} missing, {len(extra)} extra")
    return 0 if not (missing or extra or changed) else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--record", metavar="DIR", type=Path, help="write the reference outputs to DIR")
    what.add_argument("--compare", metavar="DIR", type=Path,
                      help="produce the outputs and compare them with the reference in DIR")
    parser.add_argument("--out", metavar="DIR", type=Path,
                        help="with --compare: keep the produced outputs in DIR (default: a scratch folder)")
    parser.add_argument("--recordings", metavar="DIR", type=Path,
                        help="folder of the shared example-* campaigns (default: shared/recordings "
                             "beside the repository or a parent)")
    parser.add_argument("--jobs", type=int, default=1, help="campaigns run at once (default 1)")
    args = parser.parse_args(argv)
    recordings = args.recordings if args.recordings is not None else find_recordings()
    if recordings is not None and not recordings.is_dir():
        print(f"golden: --recordings {recordings}: not a folder", file=sys.stderr)
        return 2
    if recordings is None:
        print("golden: no shared recordings found; simulated campaigns only", file=sys.stderr)
    if args.record is not None:
        if args.record.exists() and any(args.record.iterdir()):
            print(f"golden: --record {args.record}: not empty", file=sys.stderr)
            return 2
        names = produce(args.record, recordings, args.jobs)
        print(f"recorded {len(names)} campaigns, {len(digest(args.record))} files in {args.record}")
        return 0
    if not (args.compare / "MANIFEST.txt").is_file():
        print(f"golden: --compare {args.compare}: no reference (MANIFEST.txt) there", file=sys.stderr)
        return 2
    if args.out is not None:
        produce(args.out, recordings, args.jobs)
        return compare(args.compare, args.out)
    with tempfile.TemporaryDirectory(prefix="golden-out-") as scratch:
        produce(Path(scratch), recordings, args.jobs)
        return compare(args.compare, Path(scratch))


if __name__ == "__main__":
    sys.exit(main())
