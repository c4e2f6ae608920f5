"""Reactionless capture maps (capture-sim map, docs/maps.md) as NumPy arrays: capture.load_map(dir)."""

import csv
import json
import pathlib

import numpy as np

# map.csv columns read into per-solver 2-D arrays, by type.
_FLOAT = ("capture_time", "max_abs_reaction_torque", "min_reaction_sigma", "joint_rate_fraction")
_BOOL = ("captured", "held", "reactionless")
_TEXT = ("outcome",)


def load_map(path):
    """Reads a map folder written by `capture-sim map SCENARIO ... --out DIR` (map.json and map.csv).

    Returns a dict:

    - ``x``, ``y``: the grid axes (float64, map.json's values: target.position components ``axes[0]``,
      ``axes[1]`` at t = 0 [m]; for a planar robot x and y);
    - ``info``: map.json parsed (plane, axes, fixed coordinate, solvers, threshold, scenario name, base
      and target positions in the plane, cells, runs, missing);
    - ``solvers``: the solver labels in map.json order;
    - ``figures``: per solver label a dict of 2-D arrays indexed ``[ix, iy]`` (shape ``(len(x), len(y))``):
      ``captured``, ``held``, ``reactionless`` (bool), ``capture_time`` [s], ``max_abs_reaction_torque``
      [N m], ``min_reaction_sigma``, ``joint_rate_fraction`` (float64, NaN where the figure does not
      exist: not captured, LS, no velocity limit, no run), ``outcome`` (str; MISSING for a run not done).

    The floats are map.csv's shortest round-trip decimals parsed: the run summaries' doubles exactly.
    A folder whose map.csv does not match its map.json raises ValueError naming the row.
    """
    folder = pathlib.Path(path)
    info = json.loads((folder / "map.json").read_text())
    x = np.array(info["x"]["values"], dtype=np.float64)
    y = np.array(info["y"]["values"], dtype=np.float64)
    solvers = list(info["solvers"])
    shape = (len(x), len(y))
    figures = {}
    for s in solvers:
        f = {name: np.full(shape, np.nan) for name in _FLOAT}
        f.update({name: np.zeros(shape, dtype=bool) for name in _BOOL})
        f["outcome"] = np.full(shape, "MISSING", dtype=object)
        figures[s] = f
    seen = {s: np.zeros(shape, dtype=bool) for s in solvers}
    with open(folder / "map.csv", newline="") as fh:
        rows = csv.DictReader(fh)
        for line, r in enumerate(rows, start=2):
            ix, iy, s = int(r["ix"]), int(r["iy"]), r["solver"]
            if s not in figures or not (0 <= ix < shape[0] and 0 <= iy < shape[1]):
                raise ValueError(f"{folder / 'map.csv'}: row {line}: cell ({ix}, {iy}) {s} is not in map.json's grid")
            if float(r["x"]) != x[ix] or float(r["y"]) != y[iy]:
                raise ValueError(f"{folder / 'map.csv'}: row {line}: x, y differ from map.json's axes")
            f = figures[s]
            for name in _FLOAT:
                f[name][ix, iy] = float(r[name])
            for name in _BOOL:
                f[name][ix, iy] = r[name] == "true"
            f["outcome"][ix, iy] = r["outcome"]
            seen[s][ix, iy] = True
    for s in solvers:
        if not seen[s].all():
            raise ValueError(f"{folder / 'map.csv'}: {int((~seen[s]).sum())} cells of {s} have no row")
        figures[s]["outcome"] = figures[s]["outcome"].astype(str)
    return {"x": x, "y": y, "info": info, "solvers": solvers, "figures": figures}
