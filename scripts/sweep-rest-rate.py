#!/usr/bin/env python3
"""The at-rest rate of a sweep per value of one swept field, with 95% Wilson intervals.

    scripts/sweep-rest-rate.py DIR FIELD [LEVEL]

DIR is a `capture-sim sweep` output of a scenario with attitude_control (docs/capture.md "Bringing the stack
to rest"). A run succeeds when it is COMPLETED and at rest (summary.json has time_to_rest); every point with a
summary counts as a trial. Per solver and value of FIELD: successes / trials, the Wilson interval (z =
1.959963984540054, as statistics.json), the median time to rest; then the highest value whose lower bound is
at least LEVEL (default 0.9), or none.
"""
import json
import math
import os
import sys

Z = 1.959963984540054


def wilson(k, n):
    if n == 0:
        return 0.0, 0.0, 0.0
    p = k / n
    d = 1 + Z * Z / n
    c = (p + Z * Z / (2 * n)) / d
    h = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n)) / d
    return p, max(0.0, c - h), min(1.0, c + h)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    root, field = sys.argv[1], sys.argv[2]
    level = float(sys.argv[3]) if len(sys.argv) > 3 else 0.9
    with open(os.path.join(root, "sweep.json")) as f:
        fields = [p.get("field") for p in json.load(f).get("parameters", [])]
    if field not in fields:
        sys.exit(f"{root}/sweep.json: no parameter {field} (parameters: {', '.join(fields)})")
    at = fields.index(field)
    groups = {}  # (solver, value) -> [trials, successes, times]
    points = os.path.join(root, "points")
    for name in sorted(os.listdir(points)):
        d = os.path.join(points, name)
        with open(os.path.join(d, "point.json")) as f:
            value = json.load(f)["values"][at]
        runs = [(lab, os.path.join(d, lab)) for lab in sorted(os.listdir(d)) if os.path.isdir(os.path.join(d, lab))]
        for label, rd in runs or [("", d)]:
            try:
                with open(os.path.join(rd, "summary.json")) as f:
                    s = json.load(f)
            except OSError:
                continue
            g = groups.setdefault((label, value), [0, 0, []])
            g[0] += 1
            if s.get("outcome") == "COMPLETED" and "time_to_rest" in s:
                g[1] += 1
                g[2].append(float(s["time_to_rest"]))
    best = {}
    print(f"solver {field} at_rest/trials rate [95% Wilson] median time_to_rest [s]")
    for (label, value) in sorted(groups):
        n, k, times = groups[(label, value)]
        p, lo, hi = wilson(k, n)
        times.sort()
        med = f"{times[len(times) // 2] if len(times) % 2 else 0.5 * (times[len(times) // 2 - 1] + times[len(times) // 2]):.4g}" if times else "-"
        print(f"{label or '-':6s} {value:<8g} {k}/{n} {p:.3f} [{lo:.3f}, {hi:.3f}] {med}")
        if lo >= level:
            best[label] = max(best.get(label, -math.inf), value)
    for label in sorted({lab for lab, _ in groups}):
        b = best.get(label)
        print(f"{label or '-'}: highest {field} with the lower bound >= {level:g}: " + (f"{b:g}" if b is not None else "none"))


if __name__ == "__main__":
    main()
