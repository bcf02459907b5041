"""Fleet scale: diagnose every campaign of many instruments on Dask.

A calibration line diagnoses hundreds of instruments, each with several
campaigns; the campaigns are independent, so each one is a task of
``dask.distributed`` (a ``LocalCluster`` of processes with one thread each by
default, or an existing scheduler).  ``run_fleet(roots, out)``

1. finds every campaign folder below the roots (``find_campaigns``: a folder
   holding at least one recording CSV, ``# hrg-recording`` in its head; all of
   its ``*.csv`` are the campaign, exactly as ``hrg diagnose FOLDER`` reads it);
2. skips the campaigns already done (``is_done``) and submits the others;
3. writes, for each finished campaign, ``campaigns/<key>.json`` -- the JSON of
   ``hrg diagnose --json`` -- and then its done-marker ``campaigns/<key>.done``
   (the campaign, its instrument, the SHA-256 of the JSON and the size and
   modification time of every input file); both are written to a temporary
   file and renamed into place, so an interrupted run leaves either nothing or
   a whole result, and a result counts as done only when its marker names the
   same input files and the JSON's checksum matches;
4. gathers every done campaign into ``summary.csv`` and ``summary.parquet``
   and draws the fleet plots (``write_summary``).

The state is verified before it is trusted (``_check_result``): a marker that does
not validate against ``schemas/fleet_done.schema.json``, a JSON whose checksum is not
the marker's or that does not validate as ``hrg diagnose --json``, or a state entry
that is not a regular file is recomputed with a warning (``FleetResult.warnings``).
A small campaign (``TRIAGE_BYTES``) is loaded on the client first: one the loader
refuses is an error at once, without a task (a few ms each).

A worker that dies takes its running campaigns with it; the scheduler gives
them to another worker (``distributed.scheduler.allowed-failures`` times),
and only the client writes results, each once, so nothing is lost or counted
twice.  A campaign that keeps killing workers, or whose files are refused by
the loader, is reported as an error and is not marked done.

Instrument identity: the recordings' ``# instrument:`` metadata
(``Recording.meta``); when absent, the name of the campaign folder's parent
(``lab/HRG-17/2024-05-17/`` is instrument ``HRG-17``).

>>> robust_z([1.0, 1.1, 0.9, 1.0, 9.0]).round(2).tolist()
[0.0, 0.67, -0.67, 0.0, 53.96]
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import re
import shutil
import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .recording.loader import RECORDING_SUFFIXES, binary_format
from .stats import single_thread_blas

__all__ = ["Campaign", "FleetResult", "find_campaigns", "diagnose_campaign", "run_fleet",
           "is_done", "write_summary", "instrument_of", "robust_z", "simulate_fleet", "OUTLIER_Z",
           "FLEET_PARAMS"]

FORMAT = "hrg-fleet: 1"
OUTLIER_Z = 5.0                      # |robust z| above this flags a campaign's parameter
FLEET_PARAMS = ("gamma", "u1", "u2", "K")   # the article's parameters plotted across the fleet
_RECORDING_MARK = re.compile(rb"^#\s*hrg-recording\s*:", re.IGNORECASE)


# --- finding campaigns --------------------------------------------------------------------------

def _is_recording(path):
    """True when the file's head (before its header row) has a ``# hrg-recording`` line."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(8192)
    except OSError:
        return False
    if binary_format(head) is not None:       # HDF5, MATLAB, Parquet: the loader checks them
        return True
    for line in head.splitlines()[:64]:
        line = line.strip()
        if not line:
            continue
        if not line.startswith(b"#"):
            return False
        if _RECORDING_MARK.match(line):
            return True
    return False


@dataclass(frozen=True)
class Campaign:
    """One campaign folder: its label (path below its root), folder and CSV files."""
    root: str
    path: str
    label: str
    files: tuple

    @property
    def key(self) -> str:
        """File stem of its results: the label made file-safe plus a hash of the folder."""
        slug = re.sub(r"[^A-Za-z0-9._-]+", "_", self.label.replace("/", "__")).strip("_.")
        digest = hashlib.sha1(os.path.realpath(self.path).encode()).hexdigest()[:8]
        return f"{slug[:80] or 'campaign'}-{digest}"

    def folder_instrument(self) -> str:
        """Instrument named by folders: the campaign folder's parent (whatever the root given)."""
        return os.path.basename(os.path.dirname(self.path)) or os.path.basename(self.path)

    def fingerprint(self) -> list:
        """[name, size, mtime_ns] of every file: a changed input invalidates a result."""
        out = []
        for f in self.files:
            st = os.stat(f)
            out.append([os.path.basename(f), st.st_size, st.st_mtime_ns])
        return out


def find_campaigns(roots, exclude=()) -> list:
    """Every campaign folder at or below each root, sorted by label; ``exclude``: folders to skip.

    Raises ValueError when a root is not a directory or nothing is found.
    """
    roots = [os.fspath(r) for r in roots]
    skip = {os.path.realpath(e) for e in exclude}
    several = len(roots) > 1
    found, seen = [], set()
    for root in roots:
        if not os.path.isdir(root):
            raise ValueError(f"{root}: not a directory")
        base = os.path.basename(os.path.normpath(os.path.abspath(root)))
        for folder, dirs, files in os.walk(root):
            real = os.path.realpath(folder)
            if real in skip:
                dirs[:] = []
                continue
            dirs.sort()
            csvs = sorted(os.path.join(folder, f) for f in files
                          if f.lower().endswith(RECORDING_SUFFIXES)
                          and os.path.isfile(os.path.join(folder, f)))
            if not csvs or real in seen or not any(_is_recording(f) for f in csvs):
                continue
            seen.add(real)
            rel = os.path.relpath(folder, root).replace(os.sep, "/")
            label = base if rel == "." else (f"{base}/{rel}" if several else rel)
            found.append(Campaign(root=root, path=os.path.abspath(folder), label=label,
                                  files=tuple(os.path.abspath(f) for f in csvs)))
    if not found:
        raise ValueError(f"{', '.join(roots)}: no campaign folders (folders with "
                         f"'# hrg-recording' CSV files) below")
    return sorted(found, key=lambda c: c.label)


# --- one campaign (runs on a worker) ------------------------------------------------------------

def diagnosis_json(recordings, use_channels=True, noise_floor=None) -> str:
    """The text ``hrg diagnose --json FILE`` writes for these recordings (with
    ``--no-channels`` unless ``use_channels``, ``--noise-floor`` when ``noise_floor``)."""
    from .diagnose.pipeline import diagnosis_document
    from .json_document import document_text

    _, doc, _ = diagnosis_document(recordings, use_channels=use_channels,
                                   noise_floor=noise_floor)
    return document_text(doc, "diagnose")


def instrument_of(recordings):
    """The recordings' ``# instrument:`` metadata (distinct values joined by '; '), or None."""
    names = sorted({str(r.meta["instrument"]).strip() for r in recordings
                    if str(r.meta.get("instrument", "")).strip()})
    return "; ".join(names) if names else None


@single_thread_blas
def diagnose_campaign(files, use_channels=True, noise_floor=None) -> dict:
    """Load and diagnose one campaign; the task each worker runs.

    Returns ``{"json": text, "instrument": str | None, "n_files", "n_samples",
    "seconds", "cpu_seconds" (of the task's thread), "pid"}``, or ``{"error": one line}`` when the loader refuses a
    file or the finder fails (the fleet goes on).  One BLAS thread, loading included: the
    loader's column sums spun OpenBLAS threads that burnt a quarter of a core more for the
    same wall time (measured: 4.48 CPU-s in 3.65 s for 8 campaigns, 3.60 in 3.60 with one).
    """
    from .plausibility import check_readout
    from .recording.loader import load_campaign

    t0, c0 = time.perf_counter(), time.thread_time()
    try:
        recordings = load_campaign(list(files))
        check_readout(recordings, use_channels)      # swapped or reversed channels: refused
        text = diagnosis_json(recordings, use_channels, noise_floor)
    except Exception as exc:   # one campaign's failure is reported, the fleet goes on
        kind = "" if isinstance(exc, (ValueError, OSError)) else f"{type(exc).__name__}: "
        return {"error": f"{kind}{exc}".splitlines()[0] if str(exc) else type(exc).__name__,
                "pid": os.getpid()}
    return {"json": text, "instrument": instrument_of(recordings),
            "n_files": len(recordings), "n_samples": int(sum(r.n for r in recordings)),
            "seconds": time.perf_counter() - t0, "cpu_seconds": time.thread_time() - c0,
            "pid": os.getpid()}


# --- results on disk ----------------------------------------------------------------------------

def _atomic_write(path, data: bytes):
    """Write ``data`` to ``path`` through the guarded writer (``safe_io``: a temporary file in
    the same folder and a rename; never through a symlink or over an input)."""
    from . import safe_io
    safe_io.write_bytes(path, data, force=True)


def _paths(out, campaign):
    d = os.path.join(out, "campaigns")
    return os.path.join(d, campaign.key + ".json"), os.path.join(d, campaign.key + ".done")


def _options(use_channels, noise_floor):
    """The diagnose options a result was made with, as its marker records them."""
    return {"use_channels": bool(use_channels),
            "noise_floor": noise_floor.to_dict() if noise_floor is not None else None}


_VALIDATORS = {}
MAX_STATE_BYTES = 64 * 2 ** 20      # a result or marker larger than this is not one of ours


def _validator(name):
    """The JSON Schema validator of the package's ``schemas/<name>.schema.json``."""
    if name not in _VALIDATORS:
        import jsonschema
        from .json_document import schema_path
        with open(schema_path(name), encoding="utf-8") as fh:
            _VALIDATORS[name] = jsonschema.Draft202012Validator(json.load(fh))
    return _VALIDATORS[name]


def _schema_problem(doc, name):
    """None when ``doc`` validates against schema ``name``, else one short line."""
    err = next(iter(_validator(name).iter_errors(doc)), None)
    if err is None:
        return None
    where = ".".join(str(p) for p in err.absolute_path) or "(the document)"
    message = " ".join(err.message.split())
    return f"{where}: {message[:100]}"


def _read_state(path):
    """The bytes of a state file: a regular file (a FIFO or device is not opened) of at most
    ``MAX_STATE_BYTES``; None when it does not exist."""
    import stat
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError("not a regular file")
    if st.st_size > MAX_STATE_BYTES:
        raise ValueError(f"{st.st_size} bytes, larger than any result")
    with open(path, "rb") as fh:
        return fh.read(MAX_STATE_BYTES + 1)


def _check_result(out, campaign, options=None):
    """(marker, None) when the campaign's result is whole, valid and of the same inputs;
    (None, None) when there is none or it is of other inputs or options (recomputed as a
    matter of course); (None, why) when its marker or JSON does not validate (the
    marker's schema ``fleet_done``, the JSON's ``diagnose``, the checksum): recomputed
    with a warning.  ``options`` (``_options``): when given, also the same options."""
    json_path, done_path = _paths(out, campaign)
    name = os.path.basename(done_path)
    try:
        raw = _read_state(done_path)
        if raw is None:
            return None, None
        marker = json.loads(raw)
    except (OSError, ValueError, RecursionError) as exc:
        return None, f"{name}: unreadable ({' '.join(str(exc).split())[:80]})"
    problem = _schema_problem(marker, "fleet_done")
    if problem:
        return None, f"{name}: does not validate ({problem})"
    if marker["campaign"] != campaign.label:
        return None, f"{name}: names campaign {marker['campaign'][:60]!r}, not {campaign.label!r}"
    jname = os.path.basename(json_path)
    try:
        data = _read_state(json_path)
        if data is None:
            return None, f"{jname}: missing (its marker is there)"
    except (OSError, ValueError) as exc:
        return None, f"{jname}: unreadable ({' '.join(str(exc).split())[:80]})"
    if marker["sha256"] != hashlib.sha256(data).hexdigest():
        return None, f"{jname}: its SHA-256 is not the one its marker records (edited?)"
    if options is not None and any(marker.get(k) != v for k, v in options.items()):
        return None, None
    try:
        if marker["fingerprint"] != campaign.fingerprint():
            return None, None
    except OSError:
        return None, None
    try:
        doc = json.loads(data)
    except (ValueError, RecursionError):
        return None, f"{jname}: not valid JSON"
    problem = _schema_problem(doc, "diagnose")
    if problem:
        return None, f"{jname}: does not validate as hrg diagnose --json ({problem})"
    return marker, None


def _discard_odd_state(out, campaign):
    """Remove a campaign's state entries that the writer would refuse to replace (a link,
    a FIFO, a device, a directory in our ``campaigns/`` folder): its result is recomputed."""
    import stat
    for path in _paths(out, campaign):
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            continue
        if stat.S_ISDIR(st.st_mode):
            shutil.rmtree(path)
        elif not stat.S_ISREG(st.st_mode):
            os.unlink(path)


def _read_marker(out, campaign, options=None):
    """The done-marker of a campaign when its result is whole, valid and of the same inputs
    (``_check_result``), else None."""
    return _check_result(out, campaign, options)[0]


def is_done(out, campaign, use_channels=True, noise_floor=None) -> bool:
    """True when ``out`` holds a whole result of this campaign for its current files and options."""
    return _read_marker(out, campaign, _options(use_channels, noise_floor)) is not None


def _store(out, campaign, outcome, fingerprint, options):
    json_path, done_path = _paths(out, campaign)
    data = outcome["json"].encode("utf-8")
    instrument = outcome["instrument"]
    marker = {"format": FORMAT, "campaign": campaign.label, "folder": campaign.path,
              "instrument": instrument or campaign.folder_instrument(),
              "instrument_source": "metadata" if instrument else "folder",
              "n_files": outcome["n_files"], "n_samples": outcome["n_samples"],
              "seconds": outcome["seconds"], "cpu_seconds": outcome["cpu_seconds"],
              "worker_pid": outcome["pid"], "sha256": hashlib.sha256(data).hexdigest(),
              **options, "fingerprint": fingerprint}
    _atomic_write(json_path, data)                       # the result first ...
    _atomic_write(done_path, json.dumps(marker, indent=1).encode("utf-8"))   # ... then its marker


def _inside(path, folder):
    path, folder = os.path.realpath(path), os.path.realpath(folder)
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def _prepare_out(out, campaigns, force):
    """Check that ``out`` is ours to write (not an input; a fleet folder or new) and set it up."""
    for c in campaigns:
        if _inside(out, c.path):
            raise ValueError(f"{out}: is inside the campaign folder {c.path}; refusing to write "
                             f"into an input (choose another --out)")
    manifest = os.path.join(out, "fleet.json")
    if os.path.lexists(out) and not os.path.isdir(out):
        raise ValueError(f"{out}: exists and is not a directory")
    if os.path.isdir(out) and os.listdir(out) and not os.path.isfile(manifest) and not force:
        raise ValueError(f"{out}: directory is not empty and not an hrg fleet output "
                         f"(use --force to write into it)")
    os.makedirs(os.path.join(out, "campaigns"), exist_ok=True)
    for name in os.listdir(os.path.join(out, "campaigns")):   # temporaries of a killed run
        if name.startswith(".") and name.endswith(".tmp"):
            os.unlink(os.path.join(out, "campaigns", name))
    if not os.path.isfile(manifest):
        _atomic_write(manifest, json.dumps({"format": FORMAT}).encode("utf-8"))


# --- the run ------------------------------------------------------------------------------------

@dataclass
class FleetResult:
    """What ``run_fleet`` did: campaigns found, skipped as done, computed now, failed."""
    campaigns: list
    skipped: list
    computed: list
    errors: dict = field(default_factory=dict)     # label -> one-line error
    timings: dict = field(default_factory=dict)
    summary: object = None                           # pandas.DataFrame of the done campaigns
    files: dict = field(default_factory=dict)        # summary and plot paths
    warnings: list = field(default_factory=list)     # results that did not validate: recomputed


#: Dask settings of the LocalCluster.  A campaign is a task of seconds to minutes of
#: pure CPU in one thread; the worker's event loop shares the GIL with it, so its
#: periodic chores are made rarer: no statistical profiler (there is no dashboard to
#: read it), the blocked-loop tick at 1 s instead of 20 ms, the system and memory
#: monitors at 2 s and 1 s instead of 0.5 s and 0.1 s (the memory limits still act).
#: The workers keep one BLAS/OpenMP thread but not Dask's MALLOC_TRIM_THRESHOLD_=65536:
#: it turns off glibc's adaptive mmap threshold, so every array above 128 kB (a run of
#: 16 000 samples) is mapped and unmapped, page faults and all; measured 7.5 % more CPU
#: per campaign of 24 000 samples in one process (0.73 s against 0.68 s).
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1,
                                           "OPENBLAS_NUM_THREADS": 1},
}


def local_cluster(workers):
    """The LocalCluster ``hrg fleet`` starts: ``workers`` processes of one thread each,
    bound to 127.0.0.1, no dashboard, ``LOCAL_CLUSTER_CONFIG``."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address=None,
                            silence_logs=logging.ERROR)


def _start_client(scheduler, workers):
    from distributed import Client

    if scheduler:
        return Client(scheduler, timeout="10s"), None
    cluster = local_cluster(workers)
    return Client(cluster), cluster


def run_fleet(roots, out, *, scheduler=None, workers=2, force=False, use_channels=True,
              noise_floor=None, progress=True, client=None, on_result=None) -> FleetResult:
    """Diagnose every campaign below ``roots`` that ``out`` does not already hold; summarise.

    ``client``: an existing ``distributed.Client`` (else one is made: on
    ``scheduler``'s address, or a LocalCluster of ``workers`` processes).
    ``on_result(done_now, campaign)`` is called after each result is stored.
    ``use_channels``, ``noise_floor``: as ``hrg diagnose`` (``diagnose.diagnose_runs``);
    a result made with other options is not done.
    """
    out = os.fspath(out)
    t0 = time.perf_counter()
    campaigns = find_campaigns(roots, exclude=[out])
    _prepare_out(out, campaigns, force)
    skipped, notes = [], []
    for c in ([] if force else campaigns):
        marker, why = _check_result(out, c, _options(use_channels, noise_floor))
        if marker is not None:
            skipped.append(c)
        elif why:
            notes.append(f"{c.label}: {why}; recomputed")
            _discard_odd_state(out, c)
    done = {c.label for c in skipped}
    todo = [c for c in campaigns if c.label not in done]
    result = FleetResult(campaigns=campaigns, skipped=skipped, computed=[], warnings=notes)
    timings = result.timings
    bar = None
    if progress and todo:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), desc="hrg fleet", unit="campaign", file=sys.stderr,
                   dynamic_ncols=True)
    t1 = time.perf_counter()
    todo = _triage(todo, result, bar)
    timings["triage"] = time.perf_counter() - t1
    if todo:
        own = client is None
        t1 = time.perf_counter()
        if own:
            client, cluster = _start_client(scheduler, workers)
        timings["cluster_start"] = time.perf_counter() - t1
        try:
            _compute(client, todo, out, (use_channels, noise_floor), bar, on_result,
                     result)
        finally:
            if own:
                client.close()
                if cluster is not None:
                    cluster.close()
    if bar is not None:
        bar.close()
    timings["run"] = time.perf_counter() - t0
    result.summary, result.files = write_summary(out, campaigns, result.errors)
    timings["total"] = time.perf_counter() - t0
    return result


#: a campaign of at most this many bytes is loaded on the client before it is submitted:
#: a small campaign the loader refuses (empty, invalid) is an error at once, no task
TRIAGE_BYTES = 1 << 20


def _triage(todo, result, bar):
    """The campaigns to submit: a small one (``TRIAGE_BYTES``) whose files the loader
    refuses is recorded as an error here, in a few ms, without a task."""
    from .recording import load_campaign

    keep = []
    for c in todo:
        try:
            size = sum(os.path.getsize(f) for f in c.files)
        except OSError as exc:
            result.errors[c.label] = f"{exc.filename}: {exc.strerror}"
            if bar is not None:
                bar.update(1)
            continue
        if size > TRIAGE_BYTES:
            keep.append(c)
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                load_campaign(list(c.files))
        except (ValueError, OSError, MemoryError) as exc:
            result.errors[c.label] = " ".join(str(exc).split()) or type(exc).__name__
            if bar is not None:
                bar.update(1)
            continue
        keep.append(c)
    return keep


def _compute(client, todo, out, args, bar, on_result, result):
    from distributed import as_completed

    prints = {}
    t0 = time.perf_counter()
    futures = {}
    for c in todo:
        prints[c.label] = c.fingerprint()     # the inputs as they were when submitted
        token = hashlib.sha1(repr((prints[c.label], _options(*args))).encode()).hexdigest()[:8]
        fut = client.submit(diagnose_campaign, c.files, *args,
                            key=f"hrg-fleet-{c.key}-{token}", pure=False)
        futures[fut] = c
    try:
        for fut in as_completed(list(futures)):
            c = futures.pop(fut)
            try:
                outcome = fut.result()
            except Exception as exc:          # KilledWorker after repeated deaths, cancellation
                outcome = {"error": f"{type(exc).__name__}: {exc}".splitlines()[0]}
            fut.release()
            if "error" in outcome:
                result.errors[c.label] = outcome["error"]
            else:
                _store(out, c, outcome, prints[c.label], _options(*args))
                result.computed.append(c)
                if on_result is not None:
                    on_result(len(result.computed), c)
            if bar is not None:
                bar.update(1)
    finally:
        for fut in futures:
            fut.cancel()
    result.timings["compute"] = time.perf_counter() - t0


# --- the fleet summary --------------------------------------------------------------------------

def robust_z(values):
    """(x - median) / (1.4826 MAD) over the finite values; NaN where undefined (MAD = 0, < 3 values)."""
    from scipy.stats import median_abs_deviation

    x = np.asarray(values, dtype=float)
    z = np.full(x.shape, np.nan)
    ok = np.isfinite(x)
    if ok.sum() < 3:
        return z
    mad = median_abs_deviation(x[ok], scale="normal")
    if not mad > 0:
        return z
    z[ok] = (x[ok] - np.median(x[ok])) / mad
    return z


def _flatten(prefix, value, row):
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}", v, row)
    elif isinstance(value, (list, tuple)):
        row[prefix] = json.dumps(value)
    else:
        row[prefix] = value


def _summary_row(marker, doc):
    final = doc.get("final_fit", {})
    row = {"instrument": marker["instrument"], "instrument_source": marker["instrument_source"],
           "campaign": marker["campaign"], "folder": marker["folder"],
           "verdict": doc.get("verdict"),
           "effects": ";".join(item["effect"] for item in doc.get("left_out", [])),
           "n_files": marker["n_files"], "n_samples": marker["n_samples"],
           "seconds": marker["seconds"], "cpu_seconds": marker.get("cpu_seconds"),
           "noise_sigma": doc.get("noise_sigma"),
           "base_rms": doc.get("base_fit", {}).get("rms"), "final_rms": final.get("rms"),
           "error": ""}
    for name, value in final.get("params", {}).items():
        row[name] = value
        row[f"{name}_stderr"] = final.get("stderr", {}).get(name)
    if "noise_model" in doc:
        _flatten("noise_model", doc["noise_model"], row)
    return row


def write_summary(out, campaigns, errors=None):
    """Gather the done campaigns into summary.csv / summary.parquet and draw the fleet plots.

    Campaigns in ``errors`` (label -> message) get a row with verdict ``error``.
    Returns (DataFrame, {name: path}).  Outliers: a parameter of FLEET_PARAMS
    whose robust z across the fleet exceeds OUTLIER_Z (columns ``z_<p>``,
    ``outliers``).
    """
    import pandas as pd

    errors = errors or {}
    rows = []
    for c in campaigns:
        marker = _read_marker(out, c)
        row = None
        if marker is not None:
            try:
                with open(_paths(out, c)[0], "rb") as fh:
                    row = _summary_row(marker, json.loads(fh.read()))
            except (OSError, ValueError, TypeError, KeyError, AttributeError):
                row = None          # changed since it was checked: left out of the summary
        if row is not None:
            rows.append(row)
        elif c.label in errors:
            rows.append({"instrument": c.folder_instrument(), "instrument_source": "folder",
                         "campaign": c.label, "folder": c.path, "verdict": "error",
                         "effects": "", "error": errors[c.label]})
    df = pd.DataFrame(rows)
    flags = [[] for _ in rows]
    for p in FLEET_PARAMS:
        if p in df:
            z = robust_z(pd.to_numeric(df[p], errors="coerce"))
            df[f"z_{p}"] = z
            for i in np.flatnonzero(np.abs(np.nan_to_num(z)) > OUTLIER_Z):
                flags[i].append(f"{p} (z={z[i]:+.1f})")
    if rows:
        df["outliers"] = ["; ".join(f) for f in flags]
    files = {"summary.csv": os.path.join(out, "summary.csv"),
             "summary.parquet": os.path.join(out, "summary.parquet")}
    _atomic_write(files["summary.csv"], df.to_csv(index=False).encode("utf-8"))
    _atomic_write(files["summary.parquet"],
                  _parquet_ready(df).to_parquet(index=False, engine="pyarrow"))
    if rows and (df["verdict"] != "error").any():      # no plot of a fleet of errors only
        files.update(_plots(out, df))
    return df, files


def _parquet_ready(df):
    """A column holding numbers in some rows and text in others (e.g. a noise-model field) as text."""
    df = df.copy()
    for col in df.columns[df.dtypes == object]:
        kinds = {type(v) for v in df[col] if v is not None and not (isinstance(v, float) and
                                                                     math.isnan(v))}
        if len(kinds) > 1:
            df[col] = [None if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)
                       for v in df[col]]
    return df


def _plots(out, df):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = df[df["verdict"] != "error"]
    files = {}
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, p in zip(axes.ravel(), FLEET_PARAMS):
        if p not in ok or not ok[p].notna().any():
            ax.set_visible(False)
            continue
        x = ok[p].astype(float).to_numpy()
        ax.hist(x[np.isfinite(x)], bins=max(5, min(40, int(math.sqrt(len(x))) * 2)),
                color="0.6", edgecolor="0.3")
        bad = np.abs(np.nan_to_num(ok[f"z_{p}"].to_numpy(dtype=float))) > OUTLIER_Z
        for v in x[bad]:
            ax.axvline(v, color="tab:red", lw=1.2)
        ax.set_title(f"{p}: median {np.nanmedian(x):.4g}, {int(bad.sum())} outlier(s) "
                     f"|z| > {OUTLIER_Z:g}")
        ax.set_xlabel(p)
        ax.set_ylabel("campaigns")
    fig.suptitle(f"final-fit parameters across {len(ok)} campaigns "
                 f"({ok['instrument'].nunique()} instruments); red: robust-z outliers")
    fig.tight_layout()
    files["fleet_parameters.png"] = _save(fig, out, "fleet_parameters.png")
    plt.close(fig)

    names = [e for cell in ok["effects"] for e in str(cell).split(";") if e]
    counts = {n: names.count(n) for n in sorted(set(names))}
    verdicts = df["verdict"].value_counts().sort_index()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    if counts:
        a1.barh(list(counts), [100.0 * v / len(ok) for v in counts.values()], color="tab:blue")
    a1.set_xlabel(f"% of {len(ok)} campaigns")
    a1.set_title("left-out effects found")
    a2.bar(list(verdicts.index), list(verdicts.values), color="0.5")
    a2.set_ylabel("campaigns")
    a2.set_title("verdicts")
    fig.tight_layout()
    files["fleet_effects.png"] = _save(fig, out, "fleet_effects.png")
    plt.close(fig)
    return files


def _save(fig, out, name):
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    path = os.path.join(out, name)
    _atomic_write(path, buf.getvalue())
    return path


# --- a simulated fleet (tests, benchmark, trying the command) ----------------------------------

def simulate_fleet(outdir, instruments=4, campaigns=2, seed=0, *, rates=(-8.0, 12.0),
                   duration=10.0, sample_rate=100.0, effect_every=3, metadata_every=2):
    """Write ``instruments`` x ``campaigns`` small simulated campaigns below ``outdir``.

    Layout ``outdir/HRG-<i>/campaign-<j>/rate_*.csv``; each instrument has its
    own gamma, u1, u2, K drawn from ``seed``; every ``effect_every``-th campaign
    carries a drift of the wave fixed in theta (``_drift_of_the_wave``); every ``metadata_every``-th instrument names
    itself in ``# instrument:`` (``SN-<i>``), the others carry no instrument
    metadata (their folder names them).  Returns the campaign folders.
    """
    from .recording.loader import write_recording
    from .simulator import InstrumentParams, RunSpec, simulate_run

    rng = np.random.default_rng([int(seed), 18])
    folders = []
    for i in range(instruments):
        instr = InstrumentParams(K=float(rng.uniform(0.28, 0.31)), A_avg=100.0,
                                 gamma=float(rng.uniform(0.005, 0.012)),
                                 u1=float(rng.uniform(-0.008, 0.008)),
                                 u2=float(rng.uniform(-0.008, 0.008)),
                                 noise=2e-5, adc_lsb=2.0 ** -16)
        named = metadata_every and i % metadata_every == 0
        for j in range(campaigns):
            folder = os.path.join(outdir, f"HRG-{i:03d}", f"campaign-{j}")
            os.makedirs(folder, exist_ok=True)
            n = i * campaigns + j
            effects = [_drift_of_the_wave()] \
                if effect_every and n % effect_every == effect_every - 1 else []
            for k, rate in enumerate(rates):
                run = RunSpec(table_rate=math.radians(rate), duration=duration,
                              sample_rate=sample_rate, theta0=float(rng.uniform(0, math.pi)),
                              seed=int(rng.integers(2 ** 31)))
                rec, _ = simulate_run(instr, run, effects)
                rec.meta.pop("instrument", None)
                meta = {"instrument": f"SN-{i:03d}"} if named else {}
                write_recording(os.path.join(folder, f"run-{k}.csv"), rec, meta)
            folders.append(folder)
    return folders


def _drift_of_the_wave():
    """The registry's first effect that makes the wave drift with the angle, at twice
    its default size (a damping anisotropy in the registry as it stands)."""
    from .effects import EFFECTS, make
    eff = next(e for e in EFFECTS.values()
               if e.wave_drift is not None and e.fit is not None and e.fit.depends_on_theta)
    size = eff.bench.size_param
    return make(eff.name, **{size: 2 * eff.values[size]})
