"""capture.Client against a real capture-server on loopback.

Run by CTest (label python;nosan) with PYTHONPATH at the build's package root
and the binaries in CAPTURE_SERVER_BIN, CAPTURE_SIM_BIN; CAPTURE_SOURCE_DIR is
the source tree. The results are checked against capture-sim run's own files
(an independent writer) and, bit for bit, against capture.simulate."""
import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

import capture
from capture.client import CaptureError, InvalidScenario

SRC = os.environ.get("CAPTURE_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SERVER = os.environ.get("CAPTURE_SERVER_BIN", "capture-server")
SIM = os.environ.get("CAPTURE_SIM_BIN", "capture-sim")
CASE = os.path.join(SRC, "scenarios", "paper_t1_45deg_free_shape_lse.json")
STATE_RANK = {"QUEUED": 0, "RUNNING": 1, "DONE": 2, "FAILED": 2, "CANCELLED": 2}
OPERATOR = "operator-token-0123456789"
VIEWER = "viewer-token-0123456789ab"


class Server:
    """capture-server on 127.0.0.1:0 (the port read from --port-file), live
    streaming off, its data in a fresh folder; stopped by SIGTERM, killed if
    it does not stop."""

    def __init__(self, work, *extra):
        os.makedirs(work, exist_ok=True)
        port_file = os.path.join(work, "port")
        self.log = open(os.path.join(work, "server.log"), "wb")
        self.proc = subprocess.Popen([SERVER, "--listen", "127.0.0.1:0", "--port-file", port_file,
                                      "--data-dir", os.path.join(work, "data"), "--dds-domain", "-1",
                                      "--workers", "2", "--log-level", "warn", "--drain-timeout", "2", *extra],
                                     stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 15
        while not (os.path.exists(port_file) and os.path.getsize(port_file) > 0):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"capture-server did not start: {open(self.log.name).read()}")
            time.sleep(0.01)
        self.address = open(port_file).read().strip()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    s = Server(str(tmp_path_factory.mktemp("server")))
    yield s
    s.stop()


@pytest.fixture(scope="module")
def client(server):
    with capture.Client(server.address, token=None, timeout=10) as c:
        yield c


@pytest.fixture(scope="module")
def sim_files(tmp_path_factory):
    """capture-sim run of CASE: trajectory.csv (bytes) and summary.json (dict)."""
    out = str(tmp_path_factory.mktemp("sim"))
    subprocess.run([SIM, "run", CASE, "--out", out], check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "trajectory.csv"), "rb") as f:
        csv = f.read()
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    return csv, summary


def paced(path, factor):
    with open(path) as f:
        d = json.load(f)
    d["sim"]["realtime_factor"] = factor
    return d


def test_submit_watch_result(client, sim_files):
    # Paced (5x real time: ~0.7 s) so that the watch joins a live run.
    run = client.submit(paced(CASE, 5.0), request_id="py-watch-1")
    assert run.name == "runs/" + run.id and run.state in ("QUEUED", "RUNNING")
    assert run.scenario_name == "paper_t1_45deg_free_shape_lse"
    # The same key with the same scenario is the same run (idempotent retry).
    assert client.submit(paced(CASE, 5.0), request_id="py-watch-1").name == run.name

    msgs = list(client.watch(run.id, max_rate=20))
    updates = [m for m in msgs if m.kind == "update"]
    samples = [m for m in msgs if m.kind == "sample"]
    assert msgs[0].kind == "update" and msgs[-1].kind == "update"
    ranks = [STATE_RANK[u.state] for u in updates]
    assert ranks == sorted(ranks), [u.state for u in updates]
    assert [u.state for u in updates].count("DONE") == 1 and updates[-1].state == "DONE"
    assert "stats" in msgs[-1] and all("stats" not in m for m in msgs[:-1])
    assert msgs[-1].stats["dropped_samples"] == 0
    final = updates[-1]
    assert final.captured and final.held and final.run_id == run.id
    captured_events = [u for u in updates if u.event.get("kind") == "captured"]
    assert captured_events and captured_events[0].event["t"] == pytest.approx(2.49, abs=1e-9)

    ts = [s.t for s in samples]
    assert len(samples) >= 40, len(samples)  # 3.49 s of sim time at 20 Hz: ~70
    assert all(b > a for a, b in zip(ts, ts[1:]))
    phases = [s.phase for s in samples]
    # APPROACH until the capture at 2.49 s, then HOLD (the CAPTURED row at 3.49 s is off the 20 Hz grid).
    k = phases.index("HOLD")
    assert set(phases[:k]) == {"APPROACH"} and set(phases[k:]) == {"HOLD"}, phases
    assert samples[k - 1].t < 2.49 <= samples[k].t and ts[-1] > 3.4

    traj, summary = client.result(run)
    csv, raw = client.result_raw(run)
    sim_csv, sim_summary = sim_files
    # Pacing changes nothing: the server's files are capture-sim's, byte for byte.
    assert csv == sim_csv
    assert summary == sim_summary
    assert summary["captured"] and summary["final_time"] == 3.49
    header = sim_csv.split(b"\n", 1)[0].decode().split(",")
    assert list(traj) == header
    rows = [r.split(",") for r in sim_csv.decode().splitlines()[1:]]
    assert all(len(v) == len(rows) for v in traj.values())
    # Values by an independent parser (Python's float over the file's text).
    for j, name in enumerate(header):
        ref = np.array([float(r[j]) for r in rows])
        assert np.array_equal(traj[name].view(np.uint64), ref.view(np.uint64)), name

    # Live samples are the run's states: bit-equal to the trajectory rows at their t.
    index = {t: i for i, t in enumerate(traj["t"])}
    matched = 0
    for s in samples:
        i = index.get(s.t)
        if i is None:
            continue
        matched += 1
        assert s.q == [traj[f"q{k}"][i] for k in (1, 2, 3)], s.t
        assert s.base_pose == [traj["base_x"][i], traj["base_y"][i], traj["base_theta"][i]], s.t
        assert s.reaction[0] == traj["reaction_torque"][i], s.t
    assert matched >= len(samples) - 1, (matched, len(samples))

    # The bindings give the same arrays and summary, bit for bit.
    ref_traj, ref_summary = capture.simulate(CASE)
    assert list(ref_traj) == list(traj)
    for k in traj:
        assert ref_traj[k].dtype == np.float64 and ref_traj[k].shape == traj[k].shape, k
        assert np.array_equal(ref_traj[k].view(np.uint64), traj[k].view(np.uint64)), k
    assert ref_summary == summary

    got = client.get(run.id)
    assert got.state == "DONE" and got.summary["captured"] and got.scenario["name"] == run.scenario_name
    assert got.progress == 1.0 and got.robot_kind == "planar" and got.joint_count == 3


def test_spatial_result(client):
    """A URDF scenario: the client inlines robot.urdf_file (the scenario's
    folder, then the robot library) and the result is capture.simulate's."""
    case = os.path.join(SRC, "scenarios", "spatial", "servicer_7dof_free_shape_lse_position.json")
    run = client.submit(case)
    assert client.wait(run).state == "DONE"
    got = client.get(run)
    assert got.robot_kind == "urdf" and got.joint_count == 7 and got.scenario["robot"]["urdf"].startswith("<")
    traj, summary = client.result(run)
    ref_traj, ref_summary = capture.simulate(case)
    assert list(traj) == list(ref_traj) and "q7" in traj and summary["trajectory_format"] == "spatial/1"
    for k in traj:
        assert np.array_equal(ref_traj[k].view(np.uint64), traj[k].view(np.uint64)), k
    assert summary == ref_summary


def test_urdf_file_is_resolved_by_the_core(tmp_path, monkeypatch):
    """robot.urdf_file: the client calls io::resolve_urdf_file (capture._core), so a
    broken rule is InvalidScenario naming robot.urdf_file with capture-sim's rule, never
    a raw OSError or UnicodeDecodeError. No server needed."""
    from capture.client import scenario_message
    sc = json.load(open(os.path.join(SRC, "scenarios", "spatial", "servicer_7dof_free_shape_lse_position.json")))
    shutil.copy(os.path.join(SRC, "robots", "servicer_7dof.urdf"), tmp_path / "r.urdf")
    (tmp_path / "bad.urdf").write_bytes(b"<robot>\xff</robot>")
    (tmp_path / "d.urdf").mkdir()
    monkeypatch.chdir(tmp_path)  # a dict's folder: the working directory
    sc["robot"]["urdf_file"] = "r.urdf"
    msg = scenario_message(sc)
    assert msg.robot.WhichOneof("kind") == "urdf" and msg.robot.urdf == (tmp_path / "r.urdf").read_text()
    for name, rule in (("bad.urdf", "is not UTF-8 text"), ("d.urdf", "is not a regular file"),
                       ("nope.urdf", "not found in '.'"), ("../r.urdf", "'..'")):
        sc["robot"]["urdf_file"] = name
        with pytest.raises(InvalidScenario) as e:
            scenario_message(sc)
        assert e.value.field == "robot.urdf_file" and rule in e.value.rule, (name, e.value)


def test_cancel_and_list(client):
    run = client.submit(paced(CASE, 1.0))  # ~3.5 s if left alone
    with pytest.raises(CaptureError) as e:  # no result before the end
        client.result(run.id)
    assert e.value.code_name == "FAILED_PRECONDITION"
    assert client.cancel(run.id).state in ("CANCELLED", "RUNNING", "QUEUED")
    deadline = time.monotonic() + 10
    while client.get(run.id).state != "CANCELLED":
        assert time.monotonic() < deadline, client.get(run.id)
        time.sleep(0.02)
    final = list(client.watch(run.id))
    assert [m.kind for m in final] == ["update"] and final[0].state == "CANCELLED"
    with pytest.raises(CaptureError) as e:
        client.cancel(run.id)
    assert e.value.code_name == "FAILED_PRECONDITION"
    traj, summary = client.result(run.id)  # what ran before the cancel
    assert summary["outcome"] == "CANCELLED" and "reaction_torque" in traj
    assert len(traj["t"]) == 0 or traj["t"][-1] < 3.49

    runs = client.list()
    names = [r.name for r in runs]
    assert names[0] == run.name and len(names) == len(set(names)) >= 2  # newest first
    assert all("scenario" not in r or not r.scenario for r in runs)
    cancelled = client.list(state="CANCELLED")
    assert run.name in [r.name for r in cancelled] and all(r.state == "CANCELLED" for r in cancelled)
    assert [r.name for r in client.list(page_size=1, limit=2)] == names[:2]  # paged


def test_errors(client):
    with open(CASE) as f:
        bad = json.load(f)
    bad["robot"]["links"][1]["mass"] = -1
    with pytest.raises(InvalidScenario) as e:
        client.submit(bad)
    assert e.value.code_name == "INVALID_ARGUMENT"
    assert e.value.field == "scenario.robot.links[1].mass" and "> 0" in e.value.rule, e.value
    assert isinstance(e.value, capture.ScenarioError)  # as the bindings raise
    assert ("robot.links[1].mass", e.value.rule) in client.validate(bad)
    assert client.validate(CASE) == []
    # Refused locally, as the server would: an unknown field.
    bad = json.loads(open(CASE).read())
    bad["capture"]["kq"] = 1
    with pytest.raises(InvalidScenario) as e:
        client.submit(bad)
    assert "kq" in str(e.value)
    with pytest.raises(CaptureError) as e:
        client.get("runs/999999")
    assert e.value.code_name == "NOT_FOUND" and "does not exist" in e.value.message
    with pytest.raises(CaptureError) as e:
        client.get("runs/../x")
    assert e.value.code_name == "INVALID_ARGUMENT" and e.value.message.startswith("name:")


def test_timeouts_that_are_no_deadline_are_refused():
    """A timeout is a finite number of seconds in (0, 1e8]: NaN, 1e300, inf, 0 or -1 made every call end
    DEADLINE_EXCEEDED at once; refused with ValueError naming the argument, before any call (no server here)."""
    for bad in (math.nan, math.inf, 1e300, 0, -1.0, 1e8 * 1.5):
        with pytest.raises(ValueError, match="^timeout: must be a finite number of seconds"):
            capture.Client("127.0.0.1:9", timeout=bad)
        with pytest.raises(ValueError, match="^stream_timeout: must be a finite number of seconds"):
            capture.Client("127.0.0.1:9", stream_timeout=bad)
    with pytest.raises(TypeError, match="^timeout: expected a number"):
        capture.Client("127.0.0.1:9", timeout="30")
    with capture.Client("127.0.0.1:9", timeout=1e8, stream_timeout=np.float64(5)) as c:
        for bad in (math.nan, 1e300, -5):
            with pytest.raises(ValueError, match="^timeout: "):
                c.wait("runs/1", timeout=bad)
            with pytest.raises(ValueError, match="^timeout: "):
                c.submit(CASE, timeout=bad)
            with pytest.raises(ValueError, match="^timeout: "):
                c.get("runs/1", timeout=bad)
            with pytest.raises(ValueError, match="^timeout: "):
                next(c.watch("runs/1", timeout=bad))
            with pytest.raises(ValueError, match="^timeout: "):
                c.result_raw("runs/1", timeout=bad)


def test_tokens_and_tls(tmp_path):
    """A server with --tokens and mTLS (scripts/make-test-pki.sh): refused
    without a client certificate, without a token and with a viewer's token
    for a submit; accepted with the operator's."""
    pki = str(tmp_path / "pki")
    subprocess.run(["bash", os.path.join(SRC, "scripts", "make-test-pki.sh"), pki], check=True,
                   stdout=subprocess.DEVNULL)
    tokens = tmp_path / "tokens"
    tokens.write_text(f"{OPERATOR} operator alice\n{VIEWER} viewer bob\n")
    s = Server(str(tmp_path / "server"), "--tokens", str(tokens), "--tls-cert", f"{pki}/server.pem",
               "--tls-key", f"{pki}/server.key", "--tls-client-ca", f"{pki}/ca.pem")
    try:
        mtls = {"ca": f"{pki}/ca.pem", "cert": f"{pki}/client.pem", "key": f"{pki}/client.key"}
        with capture.Client(s.address, token=OPERATOR, tls=f"{pki}/ca.pem", timeout=5) as c:
            with pytest.raises(CaptureError) as e:  # no client certificate: the handshake fails
                c.list()
            assert e.value.code_name == "UNAVAILABLE"
        with capture.Client(s.address, tls=mtls, timeout=5) as c:
            with pytest.raises(CaptureError) as e:
                c.list()
            assert e.value.code_name == "UNAUTHENTICATED"
        with capture.Client(s.address, token="not-a-token-of-this-server", tls=mtls, timeout=5) as c:
            with pytest.raises(CaptureError) as e:
                c.submit(CASE)
            assert e.value.code_name == "UNAUTHENTICATED"
        with capture.Client(s.address, token=VIEWER, tls=mtls, timeout=5) as c:
            with pytest.raises(CaptureError) as e:
                c.submit(CASE)
            assert e.value.code_name == "PERMISSION_DENIED"
            assert c.list() == []
        with capture.Client(s.address, token=OPERATOR, tls=mtls, timeout=5) as c:
            run = c.submit(CASE)
            assert c.wait(run).state == "DONE"
            traj, summary = c.result(run)
            assert summary["captured"] and traj["t"][-1] == 3.49
        with capture.Client(s.address, token=VIEWER, tls=mtls, timeout=5) as c:
            assert [r.name for r in c.list()] == [run.name]  # a viewer reads
    finally:
        s.stop()
        shutil.rmtree(pki, ignore_errors=True)


def test_readme_client_block(server, tmp_path):
    """README.md's client lines (after its first block's import) run as written against the test's server."""
    with open(os.path.join(SRC, "README.md"), encoding="utf-8") as f:
        section = f.read().split("\n## Python", 1)[1].split("\n## ", 1)[0]
    block = [b.split("```", 1)[0] for b in section.split("```python\n")[1:]][1]
    assert "capture.Client(" in block and "127.0.0.1:50051" in block
    os.symlink(os.path.join(os.path.abspath(SRC), "scenarios"), tmp_path / "scenarios")
    block = "import capture\n" + block.replace("127.0.0.1:50051", server.address) + "\nprint('captured', summary['captured'], len(traj['t']))\n"
    r = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[-1] == "captured True 350", lines[-1]
    assert lines[0].startswith("update ") and "DONE" in lines[-2] and any(l.startswith("sample ") for l in lines)
