"""capture.load_map against the files of `capture-sim map` (docs/maps.md).

- A 3 x 4 planar map (LSE, LS): the axes are map.json's, every array has shape (len(x), len(y)) indexed
  [ix, iy], and every figure equals, bit for bit, the run summary of its cell (points/<k>/<solver>/summary.json,
  k = ix * len(y) + iy); LS has no reaction-singularity margin (NaN); the region is
  captured & COMPLETED & peak |T| <= threshold.
- A 2 x 2 map of the 7-DOF servicer: the joint-rate fraction is max over joints of max_abs_qd / velocity of
  the summary's joint_limits (the URDF's), bit for bit.
- A map.csv that does not match its map.json raises ValueError.
"""

import json
import pathlib
import subprocess

import numpy as np
import pytest

import capture


def run_map(capture_sim, source_dir, scenario, out, *args, duration=None):
    sc = json.loads((source_dir / scenario).read_text())
    if duration is not None:
        sc["sim"]["duration"] = duration
    path = out.parent / (out.name + "_scenario.json")
    path.write_text(json.dumps(sc))
    subprocess.run([capture_sim, "map", str(path), *args, "--robots", str(source_dir / "robots"), "--out", str(out)],
                   check=True, capture_output=True, text=True)
    return capture.load_map(out)


def summary(out, k, solver):
    return json.loads((out / "points" / f"{k:06d}" / solver / "summary.json").read_text())


def test_planar_map_equals_the_run_summaries(capture_sim, source_dir, tmp_path):
    out = tmp_path / "planar"
    m = run_map(capture_sim, source_dir, "scenarios/paper_t2_0deg_free_shape_lse.json", out,
                "--x", "0.4:1.2:3", "--y", "0:0.6:4", "--jobs", "2", duration=6)
    info = json.loads((out / "map.json").read_text())
    assert m["solvers"] == ["LSE", "LS"] == info["solvers"]
    assert m["x"].tolist() == info["x"]["values"] and len(m["x"]) == 3
    assert m["y"].tolist() == info["y"]["values"] and len(m["y"]) == 4
    assert m["x"][0] == 0.4 and m["x"][-1] == 1.2 and m["y"][0] == 0.0 and m["y"][-1] == 0.6
    assert m["info"]["plane"] == "xy" and m["info"]["robot"] == "planar"
    for s in m["solvers"]:
        f = m["figures"][s]
        for name in ("captured", "held", "reactionless", "capture_time", "max_abs_reaction_torque",
                     "min_reaction_sigma", "joint_rate_fraction", "outcome"):
            assert f[name].shape == (3, 4), name
        for ix in range(3):
            for iy in range(4):
                js = summary(out, ix * 4 + iy, s)
                assert f["outcome"][ix, iy] == js["outcome"]
                assert f["captured"][ix, iy] == js["captured"] and f["held"][ix, iy] == js["held"]
                if js["captured"]:
                    assert f["capture_time"][ix, iy] == js["capture_time"]
                else:
                    assert np.isnan(f["capture_time"][ix, iy])
                assert f["max_abs_reaction_torque"][ix, iy] == js["max_abs_reaction_torque"]
                if s == "LS":
                    assert np.isnan(f["min_reaction_sigma"][ix, iy])
                else:
                    assert f["min_reaction_sigma"][ix, iy] == js["min_reaction_sigma"]
                assert np.isnan(f["joint_rate_fraction"][ix, iy])  # the paper's links declare no qd_max
        region = (f["outcome"] == "COMPLETED") & f["captured"] & (f["max_abs_reaction_torque"] <= m["info"]["threshold"])
        assert (f["reactionless"] == region).all()
    assert m["figures"]["LSE"]["reactionless"].any() and not m["figures"]["LS"]["reactionless"].any()


def test_spatial_joint_rate_fraction(capture_sim, source_dir, tmp_path):
    out = tmp_path / "spatial"
    m = run_map(capture_sim, source_dir, "scenarios/spatial/servicer_7dof_free_shape_lse_position.json", out,
                "--x", "0.6:0.8:2", "--y", "0.05:0.15:2", "--jobs", "2", duration=1.5)
    assert m["info"]["robot"] == "urdf" and m["info"]["fixed"] == {"axis": "z", "value": 2.472}
    for s in m["solvers"]:
        rate = m["figures"][s]["joint_rate_fraction"]
        for ix in range(2):
            for iy in range(2):
                limits = summary(out, ix * 2 + iy, s)["joint_limits"]
                expect = max(j["max_abs_qd"] / j["velocity"] for j in limits if j.get("velocity", 0) > 0)
                assert rate[ix, iy] == expect


def test_a_mismatched_map_is_refused(capture_sim, source_dir, tmp_path):
    out = tmp_path / "planar"
    run_map(capture_sim, source_dir, "scenarios/paper_t2_0deg_free_shape_lse.json", out,
            "--x", "0.4:1.2:2", "--y", "0:0.6:2", "--solvers", "LSE", duration=6)
    lines = (out / "map.csv").read_text().splitlines()
    (out / "map.csv").write_text("\n".join(lines[:-1]) + "\n")  # a cell's row lost
    with pytest.raises(ValueError, match="have no row"):
        capture.load_map(out)
    (out / "map.csv").write_text("\n".join(lines[:1] + [lines[1].replace("0,0,0.4", "5,0,0.4", 1)] + lines[2:]) + "\n")
    with pytest.raises(ValueError, match="not in map.json's grid"):
        capture.load_map(out)
