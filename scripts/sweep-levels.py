#!/usr/bin/env python3
"""Percentiles of a sweep's figures per solver and per value of one swept field.

    scripts/sweep-levels.py DIR FIELD [FIGURE ...]

DIR is a `capture-sim sweep` output (sweep.json, points/NNNNNN/point.json and, per solver,
points/NNNNNN/<LABEL>/summary.json). statistics.json pools every point of a solver; this splits them by the value of FIELD
(e.g. sensing.position_noise) and prints count, p5, p50, p95 and max of each FIGURE over the
COMPLETED runs that have it (vectors: their norm), with the same estimator as statistics.json
(Hyndman-Fan type 7, numpy's default). Default figures: the grasp's contact figures.
"""
import json
import math
import os
import sys

DEFAULT = ["contact_relative_velocity", "contact_relative_angular_velocity", "grasp_linear_impulse",
           "grasp_angular_impulse", "contact_energy_lost", "base_angular_velocity_before_contact",
           "base_angular_velocity_after_contact"]


def pct(xs, p):
    h = (len(xs) - 1) * p
    j = math.floor(h)
    return xs[-1] if j + 1 >= len(xs) else xs[j] + (h - j) * (xs[j + 1] - xs[j])


def value(v):
    if isinstance(v, dict):
        return math.sqrt(sum(float(v.get(k, 0.0)) ** 2 for k in ("x", "y", "z")))
    return float(v)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    root, field = sys.argv[1], sys.argv[2]
    figures = sys.argv[3:] or DEFAULT
    with open(os.path.join(root, "sweep.json")) as f:
        fields = [p.get("field") for p in json.load(f).get("parameters", [])]
    if field not in fields:
        sys.exit(f"{root}/sweep.json: no parameter {field} (parameters: {', '.join(fields)})")
    at = fields.index(field)  # point.json's values are in the parameters' order
    groups = {}  # (solver, level) -> figure -> values
    points = os.path.join(root, "points")
    for name in sorted(os.listdir(points)):
        d = os.path.join(points, name)
        with open(os.path.join(d, "point.json")) as f:
            point = json.load(f)
        level = point["values"][at]
        runs = [(lab, os.path.join(d, lab)) for lab in sorted(os.listdir(d)) if os.path.isdir(os.path.join(d, lab))]
        if not runs:
            runs = [("", d)]
        for label, rd in runs:
            try:
                with open(os.path.join(rd, "summary.json")) as f:
                    s = json.load(f)
            except OSError:
                continue
            if s.get("outcome") != "COMPLETED":
                continue
            g = groups.setdefault((label, level), {})
            for fig in figures:
                if fig in s:
                    g.setdefault(fig, []).append(value(s[fig]))
    for fig in figures:
        print(f"{fig}: count p5 p50 p95 max")
        for (label, level) in sorted(groups):
            xs = sorted(groups[(label, level)].get(fig, []))
            if xs:
                print(f"  {label:6s} {field}={level:<10g} n={len(xs):4d}  {pct(xs, .05):.4g}  {pct(xs, .5):.4g}  "
                      f"{pct(xs, .95):.4g}  {xs[-1]:.4g}")


if __name__ == "__main__":
    main()
