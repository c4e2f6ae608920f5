#!/usr/bin/env python3
"""Two runs' outputs equal to round-off: close-runs.py RTOL OLD_DIR NEW_DIR.

trajectory.csv: the same header and row count, every column within RTOL times its scale: the
largest magnitude in either run over the column's family (joint and base rates together, joint
and base angular accelerations together, joint torques with the reaction moment; a quaternion
or an angle at least 1). A column that is round-off only (the base's attitude under a
reactionless solver, 1e-18) is judged against the motion it is round-off of, not against itself. summary.json: strings, booleans and integers identical (events, outcomes,
capture flags, step counts); each number within SUMMARY_RTOL = 1e-9 relative (a closed loop
carries a 1e-16 change of an acceleration to about 1e-11 of a capture error at its end), or
within SUMMARY_ABS = 1e-12 in SI units (figures that are round-off themselves: momentum drift,
a reactionless peak |T| of 1e-14 N m). Exit 0 and a one-line report of the worst column, else exit 1
and what differs."""
import csv, json, math, re, sys

FAMILIES = [  # (pattern, floor)
    (re.compile(r"^(base_q[wxyz]|base_theta|q\d+)$"), 1.0),
    (re.compile(r"^(base_w[xyz]|base_omega|dq\d+)$"), 0.0),
    (re.compile(r"^(base_alpha[xyz]?|ddq\d+)$"), 0.0),
    (re.compile(r"^(tau\d+|reaction_t[xyz]|reaction_torque.*)$"), 0.0),
]


def family(name):
    for i, (pat, _) in enumerate(FAMILIES):
        if pat.match(name):
            return i
    return name

rtol, old, new = float(sys.argv[1]), sys.argv[2], sys.argv[3]
problems = []
SUMMARY_RTOL, SUMMARY_ABS = 1e-9, 1e-12


def load_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(x) if x not in ("", "nan") else math.nan for x in r] for r in rows[1:]]


try:
    ha, ra = load_csv(f"{old}/trajectory.csv")
    hb, rb = load_csv(f"{new}/trajectory.csv")
except FileNotFoundError as e:
    print(f"missing {e.filename}")
    sys.exit(1)
worst, worst_col = 0.0, ""
if ha != hb:
    problems.append("trajectory.csv headers differ")
elif len(ra) != len(rb):
    problems.append(f"trajectory.csv rows {len(ra)} -> {len(rb)}")
else:
    col_max = {}
    for j, name in enumerate(ha):
        m = max([abs(r[j]) for r in ra + rb if math.isfinite(r[j])] + [0.0])
        f = family(name)
        col_max[f] = max(col_max.get(f, FAMILIES[f][1] if isinstance(f, int) else 0.0), m)
    for j, name in enumerate(ha):
        col_a = [r[j] for r in ra]
        col_b = [r[j] for r in rb]
        scale = col_max[family(name)]
        d = 0.0
        for x, y in zip(col_a, col_b):
            if math.isnan(x) and math.isnan(y):
                continue
            d = max(d, abs(x - y))
        rel = d / scale if scale > 0 else (0.0 if d == 0 else math.inf)
        if rel > worst:
            worst, worst_col = rel, name
        if rel > rtol:
            problems.append(f"column {name}: {rel:.2e} of its scale {scale:.3g}")


def walk(x, y, path, scale):
    if isinstance(x, dict) and isinstance(y, dict):
        for k in sorted(set(x) & set(y)):
            if k not in ("wall_time_s", "steps_per_second"):
                walk(x[k], y[k], f"{path}{k}.", scale)
    elif isinstance(x, list) and isinstance(y, list):
        if len(x) != len(y):
            problems.append(f"{path[:-1]}: {len(x)} -> {len(y)} entries")
            return
        nums = [abs(v) for v in x + y if isinstance(v, float) and math.isfinite(v)]
        s = max(nums) if nums else 0.0
        for i, (u, v) in enumerate(zip(x, y)):
            walk(u, v, f"{path}{i}.", s)
    elif isinstance(x, float) or isinstance(y, float):
        if isinstance(x, (int, float)) and isinstance(y, (int, float)) and not isinstance(x, bool):
            if x == y or (math.isnan(x) and math.isnan(y)):
                return
            if abs(x - y) <= SUMMARY_ABS:
                return
            if abs(x - y) > SUMMARY_RTOL * max(abs(x), abs(y)):
                problems.append(f"{path[:-1]}: {x!r} -> {y!r}")
        else:
            problems.append(f"{path[:-1]}: {x!r} -> {y!r}")
    elif x != y:
        problems.append(f"{path[:-1]}: {x!r} -> {y!r}")


with open(f"{old}/summary.json") as f:
    sa = json.load(f)
with open(f"{new}/summary.json") as f:
    sb = json.load(f)
walk(sa, sb, "", 0.0)
if problems:
    print("; ".join(problems[:8]) + (f"; ... {len(problems) - 8} more" if len(problems) > 8 else ""))
    sys.exit(1)
print(f"worst column {worst_col or '-'} at {worst:.1e} of its scale")
