"""The core bindings (capture._core) against independent computations.

- H, c, J*, b and the momentum equal, to the last bit, what the C++ core gives in a separate process
  (tests/python/dump.cpp prints them in hexfloat), for the planar reference robot and URDF robots.
- Physics through the bindings: forward dynamics inverts the free-floating inverse dynamics; the
  momentum is constant along the dynamics (finite differences); J* is the derivative of the
  end-effector position under the free base's motion (finite differences).
- simulate() equals capture-sim run's own files: every trajectory.csv column bit for bit, summary.json.
- Errors: invalid scenarios raise capture.ScenarioError with capture-sim validate's lines; bad shapes
  raise ValueError naming the argument.
"""

import decimal
import json
import subprocess
import sys

import numpy as np
import pytest

import capture

PAPER = "scenarios/paper_t1_45deg_free_shape_lse.json"
SERVICER = "scenarios/spatial/servicer_7dof_free_shape_lse_position.json"
# A paper case, its LS twin, a parametric one, LSEI with bounds, the URDF twin of a paper case, a 7-joint
# servicer, a tumbling target with a POSE task (dual arm tree), and two uncertainty sections.
RUN_CASES = [
    PAPER,
    "scenarios/paper_t2_0deg_free_shape_ls.json",
    "scenarios/paper_t1_45deg_parametric_lse.json",
    "scenarios/recovery_t1_45deg_free_shape_lsei_bounds.json",
    "scenarios/spatial/paper_t1_45deg_parametric_lse.json",
    SERVICER,
    "scenarios/spatial/dual_arm_servicer_tumbling_free_shape_lse_pose.json",
    "scenarios/uncertainty/paper_t1_45deg_free_shape_lse_uncertain.json",
    "scenarios/uncertainty/servicer_7dof_free_shape_lse_saturated.json",
]
URDFS = [("robots/servicer_7dof.urdf", "gripper_tip"), ("robots/arm6_on_base.urdf", "tool0"),
         ("robots/dual_arm_servicer.urdf", None)]


def bits(a):
    """The IEEE-754 bit patterns of a float64 array (exact comparison, -0 distinct from 0)."""
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64)).view(np.uint64)


def dump(py_dump, args, q, v):
    """capture_py_dump's quantities at (q, v), parsed from its hexfloat output."""
    stdin = " ".join(float(x).hex() for x in list(q) + list(v))
    out = subprocess.run([py_dump, *args], input=stdin, capture_output=True, text=True, check=True).stdout
    return {line.split()[0]: np.array([float.fromhex(t) for t in line.split()[1:]]) for line in out.splitlines()}


def unit_quat(rng):
    qt = rng.normal(size=4)
    return qt / np.linalg.norm(qt)


def planar_state(rng, n=3):
    q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(-2, 2, n)])
    return q, rng.normal(size=3 + n)


def spatial_state(rng, n):
    q = np.concatenate([rng.uniform(-1, 1, 3), unit_quat(rng), rng.uniform(-1.5, 1.5, n)])
    return q, rng.normal(scale=0.5, size=6 + n)


def urdf_model(source_dir, path, ee):
    text = (source_dir / path).read_text()
    if ee is None:  # the last link of the document: an arm's tip
        ee = capture.Model.from_urdf(text).frame_names[-1]
    return capture.Model.from_urdf(text, end_effector=ee), ee


# ---------------------------------------------------------------------- bit for bit


@pytest.mark.parametrize("source", ["scenario", "reference"])
def test_planar_bits_equal_the_core(source_dir, py_dump, source):
    model = capture.Model.from_scenario(source_dir / PAPER) if source == "scenario" else capture.Model.reference()
    rng = np.random.default_rng(20)
    for _ in range(5):
        q, v = planar_state(rng)
        ref = dump(py_dump, ["planar"], q, v)
        J, b = model.generalized_jacobian(q, v)
        mom = model.momentum(q, v)
        assert model.mass_matrix(q).shape == (6, 6) and J.shape == (2, 3)
        np.testing.assert_array_equal(bits(model.mass_matrix(q).ravel()), bits(ref["H"]))
        np.testing.assert_array_equal(bits(model.bias(q, v)), bits(ref["c"]))
        np.testing.assert_array_equal(bits(J.ravel()), bits(ref["J"]))
        np.testing.assert_array_equal(bits(b), bits(ref["b"]))
        np.testing.assert_array_equal(bits(mom["linear"]), bits(ref["P"]))
        np.testing.assert_array_equal(bits([mom["angular"]]), bits(ref["L"]))


@pytest.mark.parametrize("path,ee", URDFS)
def test_urdf_bits_equal_the_core(source_dir, py_dump, path, ee):
    model, ee = urdf_model(source_dir, path, ee)
    rng = np.random.default_rng(21)
    for _ in range(3):
        q, v = spatial_state(rng, model.n)
        ref = dump(py_dump, ["urdf", str(source_dir / path), ee], q, v)
        J, b = model.generalized_jacobian(q, v)
        mom = model.momentum(q, v)
        assert J.shape == (3, model.n) and model.mass_matrix(q).shape == (model.nv, model.nv)
        np.testing.assert_array_equal(bits(model.mass_matrix(q).ravel()), bits(ref["H"]))
        np.testing.assert_array_equal(bits(model.bias(q, v)), bits(ref["c"]))
        np.testing.assert_array_equal(bits(J.ravel()), bits(ref["J"]))
        np.testing.assert_array_equal(bits(b), bits(ref["b"]))
        np.testing.assert_array_equal(bits(mom["linear"]), bits(ref["P"]))
        np.testing.assert_array_equal(bits(mom["angular"]), bits(ref["L"]))


# ---------------------------------------------------------------------- physics through the bindings


def models(source_dir):
    yield capture.Model.from_scenario(source_dir / PAPER), planar_state
    for path, ee in URDFS[:2]:
        yield urdf_model(source_dir, path, ee)[0], spatial_state


def advance(model, q, v, qdot_v, eps):
    """q moved by eps along the velocity qdot_v (nv), the quaternion by the exponential map (unit)."""
    if model.kind == "planar":
        return q + eps * qdot_v
    out = q.copy()
    out[:3] += eps * qdot_v[:3]
    w = eps * qdot_v[3:6]
    angle = np.linalg.norm(w)
    axis = w / angle if angle > 0 else np.zeros(3)
    dq = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    a, b = dq, q[3:7]  # Hamilton product dq (x) quat: world-frame rotation
    out[3:7] = [a[0] * b[0] - a[1:] @ b[1:], *(a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:]))]
    out[3:7] /= np.linalg.norm(out[3:7])
    out[7:] += eps * qdot_v[6:]
    return out


def test_forward_dynamics_inverts_inverse_dynamics(source_dir):
    rng = np.random.default_rng(22)
    for model, state in models(source_dir):
        for _ in range(3):
            q, v = state(rng, model.n)
            qdd = rng.normal(size=model.n)
            vdot, tau = model.inverse_dynamics_free_floating(q, v, qdd)
            np.testing.assert_array_equal(vdot[model.base_dof:], qdd)
            back = model.forward_dynamics(q, v, tau)
            np.testing.assert_allclose(back, vdot, rtol=0, atol=1e-10 * (1 + np.abs(vdot).max()))
            # H vdot + c = [0; tau]: the base is free.
            gen = model.mass_matrix(q) @ vdot + model.bias(q, v)
            np.testing.assert_allclose(gen[:model.base_dof], 0, atol=1e-9 * np.abs(gen).max())
            np.testing.assert_allclose(gen[model.base_dof:], tau, rtol=1e-10, atol=1e-10)


def momentum_vector(model, q, v):
    m = model.momentum(q, v)
    return np.concatenate([np.atleast_1d(m["linear"]), np.atleast_1d(m["angular"])])


def test_momentum_is_constant_along_the_dynamics(source_dir):
    rng = np.random.default_rng(23)
    eps = 1e-5
    for model, state in models(source_dir):
        q, v = state(rng, model.n)
        tau = rng.normal(size=model.n) * 5
        vdot = model.forward_dynamics(q, v, tau)
        rate = (momentum_vector(model, advance(model, q, v, v, eps), v + eps * vdot)
                - momentum_vector(model, advance(model, q, v, v, -eps), v - eps * vdot)) / (2 * eps)
        scale = np.abs(momentum_vector(model, q, v)).max() + np.abs(model.mass_matrix(q) @ vdot).max()
        assert np.abs(rate).max() < 1e-7 * scale, (model.kind, rate)
        # The check can fail: the same derivative without the base's reaction (vdot = [0; qdd]) is not zero.
        wrong = vdot.copy()
        wrong[:model.base_dof] = 0
        rate_wrong = (momentum_vector(model, advance(model, q, v, v, eps), v + eps * wrong)
                      - momentum_vector(model, advance(model, q, v, v, -eps), v - eps * wrong)) / (2 * eps)
        assert np.abs(rate_wrong).max() > 1e-3 * scale


def test_generalized_jacobian_is_the_derivative_of_the_end_effector(source_dir):
    # At v = 0 (zero momentum), b = 0 and xdd = J* qdd: the end-effector moves by J* qdd along the
    # accelerations the free base takes (inverse dynamics: its momentum stays zero).
    rng = np.random.default_rng(24)
    eps = 1e-6
    for model, state in models(source_dir):
        q, _ = state(rng, model.n)
        v = np.zeros(model.nv)
        J, b = model.generalized_jacobian(q, v)
        np.testing.assert_array_equal(b, 0 * b)
        for _ in range(3):
            qdd = rng.normal(size=model.n)
            vdot, _ = model.inverse_dynamics_free_floating(q, v, qdd)
            fd = (model.end_effector_state(advance(model, q, v, vdot, eps), v)[0]
                  - model.end_effector_state(advance(model, q, v, vdot, -eps), v)[0]) / (2 * eps)
            np.testing.assert_allclose(J @ qdd, fd[:J.shape[0]], rtol=0, atol=1e-7 * (1 + np.abs(fd).max()))


def test_solvers_meet_the_task_and_zero_the_reaction(source_dir):
    # The scenarios' initial configurations (well away from kinematic and algorithmic singularities).
    rng = np.random.default_rng(25)
    for case in (PAPER, SERVICER):
        model = capture.Model.from_scenario(source_dir / case)
        q, v = model.initial_state
        v = v + rng.normal(scale=0.1, size=model.nv)
        J, b = model.generalized_jacobian(q, v)
        R = model.reaction_map(q, v)
        xdd = rng.normal(size=model.task_rows)
        qdd_ls, rep = model.solve("ls", (q, v), xdd)
        assert rep["status"] == "ok" and not rep["task_damped"]
        np.testing.assert_allclose(J @ qdd_ls + b, xdd, atol=1e-9)
        qdd, rep = model.solve("lse", (q, v), xdd)
        assert rep["status"] == "ok" and not rep["reaction_damped"]
        np.testing.assert_allclose(J @ qdd + b, xdd, atol=1e-9)
        np.testing.assert_allclose(R["R_moment"] @ qdd + R["r_moment"], 0, atol=1e-9)
        # The same sum in NumPy's order (its BLAS may add in another): equal to a few units of round-off.
        scale = np.abs(R["R_moment"]) @ np.abs(qdd) + np.abs(R["r_moment"])
        np.testing.assert_allclose(rep["reaction_moment"], R["R_moment"] @ qdd + R["r_moment"],
                                   rtol=0, atol=float(64 * np.finfo(float).eps * scale.max()))
        lo, hi = qdd - 0.1, qdd + 0.1
        qdd_i, rep = model.solve("lsei", (q, v), xdd, bounds=(lo, hi))
        assert rep["status"] == "ok" and not rep["bounds_active"]
        np.testing.assert_allclose(qdd_i, qdd, atol=1e-12)
        qdd_b, rep = model.solve("lsei", (q, v), xdd, bounds=(np.full(model.n, 2.0), np.full(model.n, 1.0)))
        assert rep["status"] == "bounds_inconsistent" and rep["infeasible_joint"] == 0
        # No solution: NaN in every element, never the memory a previous call left (it changed between calls).
        assert np.isnan(qdd_b).all(), qdd_b


# ---------------------------------------------------------------------- simulate == capture-sim run


def significant_digits(token):
    digits = token.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    return len(digits)


@pytest.mark.parametrize("case", RUN_CASES)
def test_simulate_equals_capture_sim_run(source_dir, capture_sim, tmp_path, case):
    path = source_dir / case
    subprocess.run([capture_sim, "run", str(path), "--out", str(tmp_path)], check=False, capture_output=True)
    lines = (tmp_path / "trajectory.csv").read_text().splitlines()
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    tokens = [t for r in rows for t in r]
    # The CSV's format is round-trip exact: every value is the shortest decimal that reads back as its
    # double (Python's repr), and values need up to 17 digits (no fixed, shorter precision).
    for t in tokens[:: max(1, len(tokens) // 5000)]:
        assert decimal.Decimal(t) == decimal.Decimal(repr(float(t))), t
    assert max(significant_digits(t) for t in tokens) >= 16
    csv = np.array(rows, dtype=np.float64)

    traj, summary = capture.simulate(path)
    assert list(traj) == header
    for j, name in enumerate(header):
        assert traj[name].dtype == np.float64 and traj[name].shape == (len(rows),)
        np.testing.assert_array_equal(bits(traj[name]), bits(csv[:, j]), err_msg=name)
    assert summary == json.loads((tmp_path / "summary.json").read_text())
    if case not in (PAPER, SERVICER):
        return
    # The same from the JSON text and a dict (the name is the scenario's own here).
    text = path.read_text()
    traj2, summary2 = capture.simulate(json.loads(text))
    assert summary2 == summary and all(np.array_equal(bits(traj2[k]), bits(traj[k])) for k in traj)
    csv_bytes, _ = capture.simulate(text, csv_text=True)
    assert csv_bytes == (tmp_path / "trajectory.csv").read_bytes()


def test_simulate_reports_events_and_the_paper_result(source_dir):
    traj, summary = capture.simulate(source_dir / PAPER)
    assert summary["outcome"] == "COMPLETED" and summary["captured"] and summary["held"]
    assert any(e["kind"] == "captured" for e in summary["events"]), summary["events"]
    assert np.abs(traj["reaction_torque"]).max() < 1e-10  # LSE: reactionless
    traj_ls, summary_ls = capture.simulate(source_dir / "scenarios/paper_t1_45deg_free_shape_ls.json")
    assert np.abs(traj_ls["reaction_torque"]).max() > 1e-3


# ---------------------------------------------------------------------- errors


def validate_stderr(capture_sim, path):
    r = subprocess.run([capture_sim, "validate", str(path)], capture_output=True, text=True)
    assert r.returncode == 1
    return r.stderr.rstrip("\n")


def test_invalid_scenario_raises_the_validation_messages(source_dir, capture_sim, tmp_path):
    sc = json.loads((source_dir / PAPER).read_text())
    sc["robot"]["base"]["mass"] = -1
    sc["robot"]["links"][2]["com"] = -0.5
    sc["sim"]["dt"] = 1.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(sc))
    expected = validate_stderr(capture_sim, bad)
    with pytest.raises(capture.ScenarioError) as e:
        capture.simulate(bad)
    assert str(e.value) == expected
    assert [f"{bad}: {v}" for v in e.value.violations] == expected.splitlines()
    assert {v.field for v in e.value.violations} >= {"robot.base.mass", "sim.dt"}
    assert isinstance(e.value, ValueError)
    with pytest.raises(capture.ScenarioError) as e2:  # a dict: the same violations, no path
        capture.Model.from_scenario(sc)
    assert e2.value.violations == e.value.violations
    assert str(e2.value) == "\n".join(map(str, e.value.violations))
    assert capture.validate(sc) == e.value.violations
    assert capture.validate(source_dir / PAPER) == []


def test_bad_json_and_plan_failures(source_dir, capture_sim, tmp_path):
    bad = tmp_path / "unknown.json"
    sc = json.loads((source_dir / PAPER).read_text())
    sc["robot"]["colour"] = "red"
    bad.write_text(json.dumps(sc))
    r = subprocess.run([capture_sim, "validate", str(bad)], capture_output=True, text=True)
    with pytest.raises(capture.ScenarioError) as e:
        capture.simulate(bad)
    assert "capture-sim: " + str(e.value) == r.stderr.rstrip("\n")
    assert len(e.value.violations) == 1
    with pytest.raises(OSError):
        capture.simulate(tmp_path / "missing.json")
    with pytest.raises(TypeError):
        capture.simulate(42)
    # capture-sim validate's plan check: the same line, as field 'plan'.
    invalid = source_dir / "scenarios/invalid/arm6_on_base_pose_lse.json"
    expected = validate_stderr(capture_sim, invalid)
    got = capture.validate(invalid)
    assert [f"{invalid}: {v}" for v in got] == expected.splitlines()


def test_bad_shapes_raise_value_error_naming_the_argument(source_dir):
    planar = capture.Model.from_scenario(source_dir / PAPER)
    q, v = planar.initial_state
    with pytest.raises(ValueError, match=r"^q: expected shape \(6,\), got \(5,\)$"):
        planar.mass_matrix(q[:5])
    with pytest.raises(ValueError, match=r"^q: expected shape \(6,\), got \(2, 3\)$"):
        planar.mass_matrix(q.reshape(2, 3))
    with pytest.raises(ValueError, match=r"^v: expected shape \(6,\)"):
        planar.bias(q, v[:4])
    with pytest.raises(ValueError, match=r"^tau: expected shape \(3,\)"):
        planar.forward_dynamics(q, v, [1.0])
    with pytest.raises(ValueError, match=r"^qdd: expected shape \(3,\)"):
        planar.inverse_dynamics_free_floating(q, v, np.zeros(4))
    with pytest.raises(ValueError, match=r"^q\[1\]: must be finite"):
        planar.momentum([0, np.nan, 0, 0, 0, 0], v)
    with pytest.raises(ValueError, match=r"^xdd_des: expected shape \(2,\)"):
        planar.solve("lse", (q, v), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(planar.solve("lse", [q, v], [1.0, 2.0])[0], planar.solve("lse", (q, v), [1.0, 2.0])[0])
    with pytest.raises(ValueError, match=r"^state: expected a pair"):
        planar.solve("lse", q, [1.0, 2.0])
    with pytest.raises(ValueError, match=r"^bounds: expected a pair"):
        planar.solve("lsei", (q, v), [1.0, 2.0], bounds=np.zeros(3))
    with pytest.raises(ValueError, match=r"^kind: must be one of"):
        planar.solve("qp", (q, v), [1.0, 2.0])
    with pytest.raises(ValueError, match=r"^bounds\[1\]: expected shape \(3,\)"):
        planar.solve("lsei", (q, v), [1.0, 2.0], bounds=(np.zeros(3), np.zeros(2)))
    with pytest.raises(ValueError, match=r"^q: expected an array of numbers"):
        planar.mass_matrix(["a"] * 6)
    spatial = capture.Model.from_scenario(source_dir / SERVICER)
    qs, vs = spatial.initial_state
    assert spatial.kind == "urdf" and spatial.nq == 14 and spatial.nv == 13 and len(spatial.joint_names) == 7
    bad = qs.copy()
    bad[3] += 0.1
    with pytest.raises(ValueError, match=r"^q\[3:7\]: the base quaternion"):
        spatial.mass_matrix(bad)
    with pytest.raises(ValueError, match=r"^q: expected shape \(14,\)"):
        spatial.mass_matrix(qs[:13])
    with pytest.raises(ValueError, match=r"^end_effector"):
        capture.Model.from_urdf((source_dir / "robots/servicer_7dof.urdf").read_text()).generalized_jacobian(qs, vs)
    with pytest.raises(ValueError, match=r"^end_effector: no link named 'nope'"):
        capture.Model.from_urdf((source_dir / "robots/servicer_7dof.urdf").read_text(), end_effector="nope")
    with pytest.raises(capture.ScenarioError) as e:
        capture.Model.from_urdf("<robot name='x'><link name='a'/><joint name='j' type='floating'>"
                                "<parent link='a'/><child link='b'/></joint><link name='b'/></robot>")
    assert e.value.violations and all(v.field and v.rule for v in e.value.violations)


# ---------------------------------------------------------------------- sweeps == capture-sim sweep


def sweep_cases(source_dir, tmp_path):
    yield source_dir / "scenarios/sweep_heading_speed.json"  # GRID, base_file
    campaign = json.loads((source_dir / "scenarios/campaigns/paper_45deg_free_shape_uncertain.json").read_text())
    campaign["samples"] = 10  # MONTE_CARLO with two solvers: 20 runs
    small = tmp_path / "campaign.json"
    small.write_text(json.dumps(campaign))
    yield small


def test_sweep_equals_capture_sim_sweep(source_dir, capture_sim, tmp_path):
    for i, path in enumerate(sweep_cases(source_dir, tmp_path)):
        out = tmp_path / f"out{i}"
        subprocess.run([capture_sim, "sweep", str(path), "--out", str(out), "--jobs", "2"], check=True, capture_output=True)
        csv_text, stats_text = capture._core.sweep_files(path, jobs=2)
        assert csv_text == (out / "sweep.csv").read_text()
        assert stats_text == (out / "statistics.json").read_text()
        samples, statistics = capture.sweep(path, jobs=1)  # one thread: the same results
        assert statistics == json.loads(stats_text)
        header = csv_text.splitlines()[0].split(",")
        assert list(samples) == header
        rows = len(csv_text.splitlines()) - 1
        assert all(len(a) == rows for a in samples.values())
        assert samples["index"].dtype == np.int64 and samples["captured"].dtype == bool
        assert samples["max_abs_reaction_torque"].dtype == np.float64
        first = csv_text.splitlines()[1].split(",")
        assert samples["max_abs_reaction_torque"][0] == float(first[header.index("max_abs_reaction_torque")])
    assert set(samples["solver"]) == {"LSE", "LS"}


def test_invalid_sweep_raises_capture_sims_lines(source_dir, capture_sim, tmp_path):
    sw = json.loads((source_dir / "scenarios/sweep_heading_speed.json").read_text())
    del sw["base_file"]
    sw["base"] = json.loads((source_dir / PAPER).read_text())
    sw["parameters"][0]["field"] = "target.no_such_field"
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(sw))
    r = subprocess.run([capture_sim, "sweep", str(path), "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 1
    with pytest.raises(capture.ScenarioError) as e:
        capture.sweep(path)
    assert str(e.value) == r.stderr.rstrip("\n")
    assert [v.field for v in e.value.violations] == ["parameters[0].field"]


def test_simulate_releases_the_gil(source_dir):
    # While simulate runs in a thread, the main thread runs Python code: it wakes from a short sleep long
    # before the simulation returns (with the GIL held it could only wake after).
    import threading
    import time

    sc = json.loads((source_dir / SERVICER).read_text())
    sc["sim"]["duration"] = 2 * sc["sim"]["duration"]
    sc["capture"]["hold"] = 1000.0  # run the whole duration
    started, done = threading.Event(), {}

    def work():
        started.set()
        capture.simulate(sc)
        done["t"] = time.perf_counter()

    worker = threading.Thread(target=work)
    worker.start()
    started.wait()
    time.sleep(0.05)
    woke = time.perf_counter()
    worker.join()
    assert done["t"] - woke > 0.2, done["t"] - woke


def test_bare_file_name_finds_the_urdf_next_to_it(source_dir, capture_sim, tmp_path, monkeypatch):
    """A scenario path with no folder ("x.json"): robot.urdf_file is looked up in the working directory,
    by the bindings as by capture-sim (the robot library emptied, so only the scenario's folder can serve)."""
    sc = json.loads((source_dir / SERVICER).read_text())
    sc["robot"]["urdf_file"] = "r.urdf"
    (tmp_path / "x.json").write_text(json.dumps(sc))
    (tmp_path / "r.urdf").write_text((source_dir / "robots/servicer_7dof.urdf").read_text())
    (tmp_path / "empty").mkdir()
    monkeypatch.setenv("CAPTURE_ROBOTS", str(tmp_path / "empty"))
    monkeypatch.chdir(tmp_path)
    assert capture.validate("x.json") == []
    r = subprocess.run([capture_sim, "validate", "x.json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    (tmp_path / "r.urdf").unlink()
    (v,) = capture.validate("x.json")
    assert v.field == "robot.urdf_file" and "not found in '.'" in v.rule, v


# ---------------------------------------------------------------------- nothing crashes the interpreter

HOSTILE = r"""
import json, math, pathlib, sys
import numpy as np
import capture
src = pathlib.Path(sys.argv[1])
paper = src / "scenarios/paper_t1_45deg_free_shape_lse.json"
urdf = (src / "robots/servicer_7dof.urdf").read_text()
planar = capture.Model.from_scenario(paper)
spatial = capture.Model.from_urdf(urdf, end_effector="gripper_tip")
q, v = planar.initial_state
huge = 10 ** 30
base = json.loads(paper.read_text())
base["sim"]["duration"] = 0.05
tiny_sweep = {"base": base, "design": "GRID", "parameters": [{"field": "capture.kp", "values": [7.7]}]}
sq = np.zeros(spatial.nq)
sq[3] = 1.0  # the unit quaternion (w, x, y, z)
joint0 = spatial.joint_names[0]
link0 = spatial.body_names[0]
cases = {
    "from_scenario(/dev/zero)": lambda: capture.Model.from_scenario("/dev/zero"),
    "from_scenario(/tmp)": lambda: capture.Model.from_scenario("/tmp"),
    "from_scenario(int)": lambda: capture.Model.from_scenario(12345),
    "from_scenario(NUL path)": lambda: capture.Model.from_scenario("a\0b"),
    "from_urdf(NUL)": lambda: capture.Model.from_urdf("<robot>\0</robot>"),
    "from_urdf(8 MiB)": lambda: capture.Model.from_urdf("<" * (8 << 20)),
    "from_urdf(bad ee)": lambda: capture.Model.from_urdf(urdf, end_effector="\x1b" * 100000),
    "from_urdf(offset nan)": lambda: capture.Model.from_urdf(urdf, end_effector="gripper_tip", offset=[math.nan, 0, 0]),
    "from_urdf(offset shape)": lambda: capture.Model.from_urdf(urdf, end_effector="gripper_tip", offset=np.zeros(10 ** 6)),
    "from_urdf(task)": lambda: capture.Model.from_urdf(urdf, end_effector="gripper_tip", task="x" * 10 ** 6),
    "from_urdf(axes)": lambda: capture.Model.from_urdf(urdf, end_effector="gripper_tip", reaction_axes=[huge] * 3),
    "mass_matrix(huge)": lambda: planar.mass_matrix(np.zeros(10 ** 7)),
    "mass_matrix(inf)": lambda: planar.mass_matrix(np.full(6, np.inf)),
    "mass_matrix(object)": lambda: planar.mass_matrix(np.array([object()] * 6)),
    "bias(str)": lambda: planar.bias("q", "v"),
    "solve(kind)": lambda: planar.solve("\x00" * 1000, (q, v), [0.0, 0.0]),
    "solve(T_des shape)": lambda: planar.solve("lse", (q, v), [0.0, 0.0], T_des=np.zeros(10 ** 6)),
    "solve(bounds nan)": lambda: planar.solve("lsei", (q, v), [0.0, 0.0], bounds=(np.full(3, np.nan), np.full(3, np.nan))),
    "generalized_jacobian(task)": lambda: planar.generalized_jacobian(q, v, task=huge),
    "simulate(realtime -1)": lambda: capture.simulate(paper, realtime_factor=-1.0),
    "simulate(realtime nan)": lambda: capture.simulate(paper, realtime_factor=math.nan),
    "simulate(realtime tiny)": lambda: capture.simulate(paper, realtime_factor=1e-300),
    "simulate(/dev/zero)": lambda: capture.simulate("/dev/zero"),
    "simulate(robots NUL)": lambda: capture.simulate(paper, robots="\0"),
    "simulate(dict junk)": lambda: capture.simulate({"robot": [[[[]]]] * 1000}),
    "validate(/dev/zero)": lambda: capture.validate("/dev/zero"),
    "validate(bytes)": lambda: capture.validate(b"\xff" * 100),
    "sweep(jobs 10**6)": lambda: capture.sweep(tiny_sweep, jobs=10 ** 6),
    "sweep(jobs 1025)": lambda: capture.sweep(tiny_sweep, jobs=1025),
    "sweep(jobs 0)": lambda: capture.sweep(tiny_sweep, jobs=0),
    "sweep(jobs huge)": lambda: capture.sweep(tiny_sweep, jobs=huge),
    "sweep(long field)": lambda: capture.sweep(dict(tiny_sweep, parameters=[{"field": "capture.kp" + "x" * 30000, "values": [1]}])),
    "sweep(index)": lambda: capture.sweep(dict(tiny_sweep, parameters=[{"field": "initial_state.q[99999999999999999999]", "values": [1]}])),
    "sweep(/dev/zero)": lambda: capture.sweep("/dev/zero"),
    "resolve_urdf_file(junk)": lambda: capture._core._resolve_urdf_file(b"\xff" * 64, "/nonexistent"),
    # an argument never ignored: offset without end_effector, task on a planar model
    "from_urdf(offset nan, no ee)": lambda: capture.Model.from_urdf(urdf, offset=[math.nan] * 3),
    "from_urdf(offset 10**6, no ee)": lambda: capture.Model.from_urdf(urdf, offset=[1] * 10 ** 6),
    "generalized_jacobian(planar task)": lambda: planar.generalized_jacobian(q, v, task="pose"),
    "reaction_map(planar task)": lambda: planar.reaction_map(q, v, task="x" * 10 ** 6),
    # finite inputs whose arithmetic overflows: a non-finite result never says 'ok'
    "solve(state 1e308)": lambda: planar.solve("lse", (np.full(len(q), 1e308), np.full(len(v), 1e308)), [1e308, 1e308]),
    "solve(xdd 1e308)": lambda: planar.solve("lse", (q, v), [1e308, -1e308]),
    "solve(urdf xdd 1e308)": lambda: spatial.solve("lse", (sq, np.zeros(spatial.nv)), np.full(spatial.task_rows, 1e308)),
    # names no reader sees as written
    "from_urdf(empty joint name)": lambda: capture.Model.from_urdf(urdf.replace(f'name="{joint0}"', 'name=""', 1)),
    "from_urdf(blank link name)": lambda: capture.Model.from_urdf(urdf.replace(f'"{link0}"', '" "')),
    "from_urdf(bidi robot name)": lambda: capture.Model.from_urdf(urdf.replace('<robot name="', '<robot name="\u202e', 1)),
    # a field swept twice (the second silently overrode the first)
    "sweep(field twice)": lambda: capture.sweep(dict(tiny_sweep, parameters=[{"field": "capture.kp", "values": [2, 5]},
                                                                             {"field": "capture.kp", "values": [3]}])),
}
errors = (ValueError, TypeError, OverflowError, OSError, RuntimeError, capture.ScenarioError)
accepted = []
for name, call in cases.items():
    try:
        call()
        accepted.append(name)
    except errors:
        pass
    except BaseException as e:  # noqa: BLE001 - anything else is a defect worth naming
        print(f"{name}: {type(e).__name__}: {e}"[:300])
        sys.exit(3)
print("accepted:", accepted)
print("survived", len(cases))
"""


def test_absurd_arguments_raise_python_errors_never_crash(source_dir, tmp_path):
    # One interpreter for every case: a crash (SIGSEGV, SIGABRT) ends it with a signal, which fails the test.
    script = tmp_path / "hostile.py"
    script.write_text(HOSTILE)
    r = subprocess.run([sys.executable, str(script), str(source_dir)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    assert "survived" in r.stdout
    # Only a value a scenario could hold anyway may pass: nothing here is one.
    assert "accepted: []" in r.stdout, r.stdout


def test_errors_echo_arguments_escaped(source_dir):
    """An argument echoed in a message reaches a terminal: its control characters escaped, the echo bounded."""
    urdf = (source_dir / "robots/servicer_7dof.urdf").read_text()
    with pytest.raises(ValueError) as e:
        capture.Model.from_urdf(urdf, end_effector="\x1b]0;TITLE\x07" * 1000)
    assert "\x1b" not in str(e.value) and "\x07" not in str(e.value) and len(str(e.value)) < 1000, str(e.value)[:200]
    planar = capture.Model.from_scenario(source_dir / PAPER)
    q, v = planar.initial_state
    with pytest.raises(ValueError, match="^task: a planar model's task") as e:
        planar.generalized_jacobian(q, v, task="\x1b[2J" * 1000)
    assert "\x1b" not in str(e.value) and len(str(e.value)) < 1000
    assert planar.generalized_jacobian(q, v, task="position_xy")[0].shape == (2, planar.n)


# ---------------------------------------------------------------------- URDF warnings, the mount

SPART_IIWA = "scenarios/field/spart_kuka_iiwa_mounted_reactionless_lse.json"


def cli_warnings(capture_sim, path):
    """capture-sim validate's 'FILE: warning: field: rule' lines, as 'field: rule'."""
    r = subprocess.run([capture_sim, "validate", str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return [line.split(": warning: ", 1)[1] for line in r.stderr.splitlines() if ": warning: " in line]


def test_validate_returns_the_warnings_capture_sim_prints(source_dir, capture_sim, tmp_path):
    path = source_dir / SPART_IIWA
    violations, warnings = capture.validate(path, return_warnings=True)
    assert violations == []
    assert [str(w) for w in warnings] == cli_warnings(capture_sim, path)
    # SPART's iiwa: <dynamics damping="0.5"> on each of its 7 joints, one warning each, on robot.urdf
    assert len(warnings) == 7
    assert all(isinstance(w, capture.Violation) and w.field == "robot.urdf" for w in warnings)
    assert all("damping" in w.rule for w in warnings)
    assert capture.validate(path) == []  # without the keyword: the violations only, as before
    # the joint losses switched off: one warning more, on the field that did it
    sc = json.loads(path.read_text())
    sc["robot"]["joint_losses"] = {"off": True}
    off = tmp_path / "off.json"
    off.write_text(json.dumps(sc))
    v2, w2 = capture.validate(off, return_warnings=True)
    assert v2 == []
    assert [str(w) for w in w2] == cli_warnings(capture_sim, off)
    assert w2[-1].field == "robot.joint_losses.off"
    # an invalid scenario: its violations and the warnings loading still made
    sc["robot"]["mount"]["mass"] = 0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(sc))
    v3, _ = capture.validate(bad, return_warnings=True)
    assert [v.field for v in v3] == ["robot.mount.mass"]
    assert v3 == capture.validate(bad)
    # a planar scenario loads no URDF: no warnings
    assert capture.validate(source_dir / PAPER, return_warnings=True) == ([], [])


def test_the_mount_makes_the_base(source_dir):
    """robot.mount through the bindings: the base is the mount's body (its frame name), carrying its mass."""
    model = capture.Model.from_scenario(source_dir / SPART_IIWA)
    sc = json.loads((source_dir / SPART_IIWA).read_text())
    assert model.kind == "urdf"
    assert model.n == 7
    assert model.body_names[0] == sc["robot"]["mount"]["name"] == "bus"
    # SPART's iiwa links 1..7: 4 + 4 + 3 + 2.7 + 1.7 + 1.8 + 0.3 kg; link 0 is massless; the bus 200 kg
    assert model.total_mass == pytest.approx(200.0 + 17.5, rel=1e-12)
    q, v = model.initial_state
    H = model.mass_matrix(q)
    assert H[0, 0] == pytest.approx(217.5, rel=1e-12)  # the whole system's mass on the base's translation
    traj, summary = capture.simulate(source_dir / SPART_IIWA)
    assert summary["captured"] and summary["held"]
    assert summary["max_abs_reaction_torque"] < 1e-9  # LSE reactionless (docs/robots.md)
    assert len(summary["warnings"]) == 7
