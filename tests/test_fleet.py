"""hrg fleet on Dask: same results as hrg diagnose, a killed worker and an interrupted run lose
nothing and count nothing twice, resume skips only whole results.

Small simulated campaigns (``fleet.simulate_fleet``); one LocalCluster of 2 worker processes
on 127.0.0.1 is shared by the in-process tests, the interruption runs the CLI in a subprocess.
"""
from __future__ import annotations

import glob
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from hrg_symbolic import cli
from hrg_symbolic.fleet import (OUTLIER_Z, diagnose_campaign, find_campaigns, instrument_of,
                                is_done, robust_z, run_fleet, simulate_fleet)
from hrg_symbolic.gyro_noise import NoiseModel, parse_noise_spec
from hrg_symbolic.recording import load_campaign

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
N_INSTRUMENTS, N_CAMPAIGNS = 3, 2        # 6 campaigns of 2 runs x 5 s x 100 Hz


@pytest.fixture(scope="module")
def fleet_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("fleet") / "lab"
    simulate_fleet(root, N_INSTRUMENTS, N_CAMPAIGNS, seed=5, duration=5.0)
    (root / "HRG-000" / "notes").mkdir()
    (root / "HRG-000" / "notes" / "table.csv").write_text("a,b\n1,2\n")   # not a recording
    return root


@pytest.fixture(scope="module")
def reference(fleet_root, tmp_path_factory):
    """label -> the bytes `hrg diagnose FOLDER --json FILE` writes, run serially in-process."""
    d = tmp_path_factory.mktemp("reference")
    out = {}
    for c in find_campaigns([fleet_root]):
        path = d / (c.key + ".json")
        # 3: the small test campaigns' runs are too short to trust; the JSON is written
        assert cli.main(["diagnose", c.path, "--json", str(path), "--quiet"]) in (0, 3)
        out[c.label] = path.read_bytes()
    return out


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=50)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def _results(out):
    return {os.path.basename(p): open(p, "rb").read()
            for p in glob.glob(os.path.join(out, "campaigns", "*.json"))}


def _by_label(out, campaigns):
    res = {}
    for c in campaigns:
        with open(os.path.join(out, "campaigns", c.key + ".json"), "rb") as fh:
            res[c.label] = fh.read()
    return res


def test_campaigns_found_and_instruments_named(fleet_root):
    camps = find_campaigns([fleet_root])
    assert len(camps) == N_INSTRUMENTS * N_CAMPAIGNS          # notes/table.csv is no campaign
    assert [c.label for c in camps][:3] == ["HRG-000/campaign-0", "HRG-000/campaign-1",
                                            "HRG-001/campaign-0"]
    assert len({c.key for c in camps}) == len(camps)
    # simulate_fleet names even-numbered instruments in '# instrument:' metadata only
    one = find_campaigns([fleet_root / "HRG-001"])[0]
    assert instrument_of(load_campaign(camps[0].path)) == "SN-000"
    assert instrument_of(load_campaign(one.path)) is None
    assert find_campaigns([fleet_root / "HRG-001"])[0].folder_instrument() == "HRG-001"


@pytest.mark.slow
def test_killed_worker_reruns_its_campaigns_results_identical(fleet_root, reference, client,
                                                              tmp_path):
    out = tmp_path / "out"
    killed = {}

    def kill_one_busy_worker(done_now, campaign):
        if killed:
            return
        pids = client.run(os.getpid)
        busy = {w: ks for w, ks in client.processing().items() if ks and w in pids}
        if not busy:
            return
        addr, keys = sorted(busy.items())[0]
        pid = pids[addr]
        os.kill(pid, signal.SIGKILL)                   # at once: it is still holding `keys`
        killed.update(addr=addr, pid=pid, keys=list(keys))

    res = run_fleet([fleet_root], out, client=client, progress=False,
                    on_result=kill_one_busy_worker)
    assert killed and killed["keys"], "no worker was busy when a result arrived"
    deadline = time.time() + 20
    while killed["addr"] in client.scheduler_info()["workers"] and time.time() < deadline:
        time.sleep(0.1)
    assert killed["addr"] not in client.scheduler_info()["workers"]    # it really died
    held = [c for c in res.campaigns if any(c.key in str(k) for k in killed["keys"])]
    assert held                                        # its campaigns were diagnosed elsewhere:
    for c in held:
        with open(out / "campaigns" / (c.key + ".done")) as fh:
            assert json.load(fh)["worker_pid"] != killed["pid"]
    labels = [c.label for c in res.computed]
    assert sorted(labels) == sorted(reference) and len(set(labels)) == len(labels)
    assert not res.errors and not res.skipped
    assert _by_label(out, res.campaigns) == reference          # byte for byte hrg diagnose --json
    assert len(_results(out)) == len(reference)
    df = pd.read_parquet(out / "summary.parquet")
    csv = pd.read_csv(out / "summary.csv")
    assert sorted(df["campaign"]) == sorted(reference) and len(csv) == len(df)
    for _, row in df.iterrows():
        doc = json.loads(reference[row["campaign"]])
        assert row["verdict"] == doc["verdict"]
        assert row["gamma"] == doc["final_fit"]["params"]["gamma"]
        assert row["gamma_stderr"] == doc["final_fit"]["stderr"]["gamma"]
        assert row["effects"] == ";".join(e["effect"] for e in doc["left_out"])
    named = dict(zip(df["campaign"], df["instrument"]))
    assert named["HRG-000/campaign-0"] == "SN-000" and named["HRG-001/campaign-0"] == "HRG-001"
    assert np.array_equal(np.nan_to_num(df["z_gamma"].to_numpy(), nan=9e9),
                          np.nan_to_num(robust_z(df["gamma"]), nan=9e9))
    assert os.path.getsize(out / "fleet_parameters.png") > 10_000
    assert os.path.getsize(out / "fleet_effects.png") > 5_000
    # a second run finds everything done and computes nothing
    again = run_fleet([fleet_root], out, client=client, progress=False)
    assert not again.computed and len(again.skipped) == len(reference)
    # ... but not for another choice of --no-channels or --noise-floor
    assert not any(is_done(out, c, use_channels=False) for c in res.campaigns)
    floor = NoiseModel(bias_instability=1e-6)
    assert not any(is_done(out, c, noise_floor=floor) for c in res.campaigns)


@pytest.mark.slow
def test_a_worker_with_a_noise_floor_writes_what_hrg_diagnose_writes(fleet_root, tmp_path):
    """``hrg fleet --noise-floor`` hands the floor to each campaign's diagnosis: the
    worker's JSON is byte for byte ``hrg diagnose --noise-floor``'s, and it differs
    from the one without the floor."""
    spec = "bias_instability=0.3deg/h"
    c = find_campaigns([fleet_root])[0]
    path = tmp_path / "d.json"
    assert cli.main(["diagnose", c.path, "--noise-floor", spec, "--json", str(path),
                     "--quiet"]) in (0, 3)
    got = diagnose_campaign(c.files, True, parse_noise_spec(spec))
    assert got["json"].encode("utf-8") == path.read_bytes()
    assert json.loads(got["json"])["noise_floor"]["bias_instability_deg_per_h"] == 0.3
    assert diagnose_campaign(c.files)["json"] != got["json"]


@pytest.mark.slow
def test_interrupted_run_resumes_without_loss_or_duplicates(fleet_root, reference, client,
                                                            tmp_path):
    root = tmp_path / "lab"
    shutil.copytree(fleet_root, root)                      # copy2 keeps the files' times
    bad = root / "HRG-009" / "campaign-0"
    bad.mkdir(parents=True)
    shutil.copy2(next((root / "HRG-000" / "campaign-0").glob("*.csv")), bad / "run-0.csv")
    with open(bad / "run-0.csv", "a") as fh:
        fh.write("oops,1,2\n")
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=REPO + os.pathsep + os.environ.get("PYTHONPATH", ""),
               MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, "-m", "hrg_symbolic.cli", "fleet", str(root),
                             "--out", str(out), "--workers", "2", "--quiet"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 60
    try:
        while len(glob.glob(str(out / "campaigns" / "*.done"))) < 2 and time.time() < deadline:
            assert proc.poll() is None, "the fleet run ended before it could be interrupted"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)                # the client and its workers
        proc.wait()
    camps = find_campaigns([root], exclude=[out])
    done = [c for c in camps if is_done(out, c)]
    assert 2 <= len(done) < len(reference), "the run was not interrupted mid-way"
    # a partly written result never counts as done: truncate one result, orphan another
    victim = done[0]
    path = out / "campaigns" / (victim.key + ".json")
    path.write_bytes(path.read_bytes()[:100])
    pending = next(c for c in camps if c not in done and c.path != str(bad))
    (out / "campaigns" / (pending.key + ".json")).write_text('{"verdict": "consistent"}')
    (out / "campaigns" / ".leftover.json.abc.tmp").write_text("{")
    intact = {c.label for c in done[1:]}

    res = run_fleet([root], out, client=client, progress=False)
    assert {c.label for c in res.skipped} == intact
    assert {c.label for c in res.computed} == set(reference) - intact     # none twice
    assert set(res.errors) == {"HRG-009/campaign-0"}
    assert re.search(r"run-0\.csv:\d+: column t: not a number", res.errors["HRG-009/campaign-0"])
    got = _by_label(out, [c for c in camps if c.path != str(bad)])
    assert got == reference
    assert not glob.glob(str(out / "campaigns" / ".*.tmp"))
    df = pd.read_csv(out / "summary.csv")
    assert len(df) == len(reference) + 1 and df["campaign"].is_unique
    assert df.set_index("campaign").loc["HRG-009/campaign-0", "verdict"] == "error"


def test_robust_z_flags_only_the_outlier():
    rng = np.random.default_rng(1)
    x = rng.normal(0.01, 1e-4, 40)
    assert not (np.abs(robust_z(x)) > OUTLIER_Z).any()
    x[7] = 0.01 + 2e-3                                     # 20 sigma off the fleet
    assert np.flatnonzero(np.abs(robust_z(x)) > OUTLIER_Z).tolist() == [7]
    assert np.isnan(robust_z([1.0, 2.0])).all()           # too few to judge


def test_bad_options_and_outputs_refused(fleet_root, tmp_path, capsys):
    inside = find_campaigns([fleet_root])[0].path
    before = sorted(os.listdir(inside))
    cases = [(["-o", os.path.join(inside, "res")], "refusing to write into an input"),
             (["--workers", "0"], "--workers"),
             (["-o", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"],
              "--workers")]
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    cases.append((["-o", str(other)], "not an hrg fleet output"))
    for extra, text in cases:
        assert cli.main(["fleet", str(fleet_root), "--quiet"] + extra) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and text in err, err
    assert cli.main(["fleet", str(tmp_path / "missing")]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert sorted(os.listdir(inside)) == before and os.listdir(other) == ["keep.txt"]


@pytest.mark.slow
def test_cli_on_an_existing_scheduler(fleet_root, reference, client, tmp_path, capsys):
    one = find_campaigns([fleet_root])[3]
    root = tmp_path / "lab"
    shutil.copytree(one.path, root / "HRG-X" / "c")
    out = tmp_path / "out"
    assert cli.main(["fleet", str(root), "--out", str(out), "--quiet",
                     "--scheduler", client.scheduler.address]) == 0
    text = capsys.readouterr().out
    assert "1 campaigns: 1 diagnosed now, 0 already done, 0 failed" in text
    (res,) = glob.glob(str(out / "campaigns" / "*.json"))
    assert open(res, "rb").read() == reference[one.label]
    row = pd.read_csv(out / "summary.csv").iloc[0]
    assert one.label == "HRG-001/campaign-1"               # no '# instrument:' metadata:
    assert row["instrument"] == "HRG-X" and row["campaign"] == "HRG-X/c"   # its folder names it
