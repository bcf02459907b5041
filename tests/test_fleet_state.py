"""hrg fleet's state on disk is verified: a .done marker or campaign JSON that does not
validate is recomputed with a warning (never a traceback); an empty or invalid small
campaign is refused on the client, without a task, in milliseconds.

One in-process Dask client (threads) for the whole module; a fleet of 3 small campaigns.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import time

import pytest

from hrg_symbolic.fleet import _paths, find_campaigns, is_done, run_fleet, simulate_fleet


@pytest.fixture(scope="module")
def client():
    from distributed import Client
    c = Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None)
    yield c
    c.close()


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    root = tmp_path_factory.mktemp("fleetstate") / "lab"
    simulate_fleet(root, 3, 1, seed=3, duration=5.0, effect_every=0)
    return root


@pytest.fixture(scope="module")
def first_run(fleet, client, tmp_path_factory):
    out = tmp_path_factory.mktemp("fleetstate-out") / "out"
    res = run_fleet([fleet], out, client=client, progress=False)
    assert len(res.computed) == 3 and not res.errors and not res.warnings
    return out


def _fresh(first_run, tmp_path):
    """A copy of the first run's output folder (its results valid for the same inputs)."""
    out = tmp_path / "out"
    shutil.copytree(first_run, out)
    return out


def _run(fleet, out, client):
    return run_fleet([fleet], out, client=client, progress=False)


def _edit_marker(path, fn):
    with open(path) as fh:
        marker = json.load(fh)
    fn(marker)
    with open(path, "w") as fh:
        json.dump(marker, fh)


@pytest.mark.slow
def test_edited_state_is_recomputed_with_a_warning(fleet, first_run, tmp_path, client):
    out = _fresh(first_run, tmp_path)
    camps = find_campaigns([fleet])
    reference = {c.label: open(_paths(out, c)[0], "rb").read() for c in camps}
    j0, d0 = _paths(out, camps[0])
    j1, d1 = _paths(out, camps[1])
    j2, d2 = _paths(out, camps[2])
    _edit_marker(d0, lambda m: m.pop("instrument"))                 # a missing field
    doc = json.loads(open(j1).read())
    doc["final_fit"] = []                                            # a wrong type ...
    data = json.dumps(doc).encode()
    with open(j1, "wb") as fh:
        fh.write(data)
    _edit_marker(d1, lambda m: m.update(sha256=hashlib.sha256(data).hexdigest()))  # ... sealed
    with open(d2, "wb") as fh:
        fh.write(b"\x00\xff not json")                               # garbage
    assert not any(is_done(out, c) for c in camps)
    second = _run(fleet, out, client)
    assert sorted(c.label for c in second.computed) == sorted(c.label for c in camps)
    assert len(second.warnings) == 3, second.warnings
    text = " | ".join(second.warnings)
    assert "instrument" in text and "final_fit" in text and "unreadable" in text
    assert all("recomputed" in w for w in second.warnings)
    assert all(is_done(out, c) for c in camps)
    assert {c.label: open(_paths(out, c)[0], "rb").read() for c in camps} == reference
    assert len(second.summary) == 3
    # the JSON edited but its marker not: the checksum catches it
    with open(j0, "ab") as fh:
        fh.write(b" ")
    third = _run(fleet, out, client)
    assert [c.label for c in third.computed] == [camps[0].label]
    assert "SHA-256" in third.warnings[0]
    # nothing changed: nothing recomputed, no warning
    fourth = _run(fleet, out, client)
    assert not fourth.computed and not fourth.warnings and len(fourth.skipped) == 3


@pytest.mark.slow
def test_a_fifo_as_marker_is_recomputed_without_blocking(fleet, first_run, tmp_path, client):
    out = _fresh(first_run, tmp_path)
    res = _run(fleet, out, client)
    assert not res.computed and len(res.skipped) == 3
    c = res.campaigns[0]
    done = _paths(out, c)[1]
    os.unlink(done)
    os.mkfifo(done)
    t0 = time.monotonic()
    assert not is_done(out, c)
    assert time.monotonic() - t0 < 1
    again = _run(fleet, out, client)
    assert [x.label for x in again.computed] == [c.label]
    assert "not a regular file" in again.warnings[0]
    # the result a FIFO, its marker intact; another campaign's marker; a directory
    saved = open(done, "rb").read()
    os.unlink(_paths(out, c)[0])
    os.mkfifo(_paths(out, c)[0])
    shutil.copy(_paths(out, res.campaigns[1])[1], _paths(out, res.campaigns[2])[1])
    os.unlink(done)
    with open(done, "wb") as fh:
        fh.write(saved)
    t0 = time.monotonic()
    again = _run(fleet, out, client)
    assert sorted(x.label for x in again.computed) == sorted([c.label, res.campaigns[2].label])
    assert len(again.warnings) == 2 and any("names campaign" in w for w in again.warnings)
    assert all(is_done(out, x) for x in res.campaigns)


@pytest.mark.slow
def test_cli_warns_and_recomputes(fleet, first_run, tmp_path):
    out = _fresh(first_run, tmp_path)
    cmd = [sys.executable, "-m", "hrg_symbolic.cli", "fleet", str(fleet), "-o", str(out),
           "--workers", "1", "--quiet"]
    camps = find_campaigns([fleet])
    _edit_marker(_paths(out, camps[0])[1], lambda m: m.update(n_files="many"))
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    warn = [line for line in p.stderr.splitlines() if line.startswith("hrg: warning:")]
    assert len(warn) == 1 and "n_files" in warn[0] and "recomputed" in warn[0], p.stderr
    assert "1 diagnosed now, 2 already done" in p.stdout


BAD = {
    "only_metadata.csv": "# hrg-recording: 1\n# table_rate: 1 rad/s\n# sample_period: 0.01 s\n",
    "no_rows.csv": "# hrg-recording: 1\n# table_rate: 1 rad/s\n# sample_period: 0.01 s\nt,dpsi\n",
    "bad_cell.csv": "# hrg-recording: 1\n# table_rate: 0.1 rad/s\n# sample_period: 0.01 s\n"
                    "t,dpsi\n0.01,0.001\n0.02,x\n",
    "no_rate.csv": "# hrg-recording: 1\n# sample_period: 0.01 s\nt,dpsi\n0.01,0.001\n",
}


def make_bad_fleet(root, n):
    """``n`` campaign folders, each one small recording the loader refuses."""
    names = sorted(BAD)
    for i in range(n):
        d = os.path.join(root, f"BAD-{i:04d}", "c")
        os.makedirs(d)
        name = names[i % len(names)]
        with open(os.path.join(d, name), "w") as fh:
            fh.write(BAD[name])


def test_bad_campaigns_refused_on_the_client_in_ms(tmp_path):
    make_bad_fleet(tmp_path / "bad", 40)
    t0 = time.perf_counter()
    # no cluster is started: the scheduler address is never contacted
    res = run_fleet([tmp_path / "bad"], tmp_path / "out", scheduler="tcp://127.0.0.1:9",
                    progress=False)
    elapsed = time.perf_counter() - t0
    assert len(res.errors) == 40 and not res.computed
    assert all(res.errors.values())
    assert "cluster_start" not in res.timings
    assert res.timings["triage"] / 40 < 0.05, res.timings     # the benchmark measures ~ms
    assert elapsed < 40 * 0.25
