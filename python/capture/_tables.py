"""Pure-Python helpers of the core bindings: the sweep table (sweep.csv) as NumPy arrays."""

import csv
import io
import json

import numpy as np

from . import _core

_TEXT_COLUMNS = {"solver", "outcome", "failure"}
_BOOL_COLUMNS = {"captured", "held"}


def sweep_table(csv_text):
    """sweep.csv text -> {column: array}: index int64; solver, outcome, failure str; captured, held bool;
    the swept parameters and the figures float64 (the CSV's shortest round-trip decimals, exact)."""
    rows = list(csv.reader(io.StringIO(csv_text)))
    header, body = rows[0], rows[1:]
    table = {}
    for j, name in enumerate(header):
        column = [r[j] for r in body]
        if name == "index":
            table[name] = np.array([int(x) for x in column], dtype=np.int64)
        elif name in _TEXT_COLUMNS:
            table[name] = np.array(column, dtype=str)
        elif name in _BOOL_COLUMNS:
            table[name] = np.array([x == "true" for x in column], dtype=bool)
        else:
            table[name] = np.array([float(x) for x in column], dtype=np.float64)
    return table


def sweep(sweep, jobs=None, robots=None):
    """Runs a parameter sweep or Monte Carlo campaign (capture.v1.Sweep: dict, JSON text or path) like
    `capture-sim sweep SWEEP --out DIR` and returns (samples, statistics):

    samples: sweep.csv as a dict of arrays (one row per point, and per solver with Sweep.solvers; see
    sweep_table), statistics: statistics.json parsed (capture rates with Wilson intervals, percentiles).
    Points run on `jobs` threads (default: every core) with the GIL released. Nothing is written to disk.
    An invalid sweep raises capture.ScenarioError; an invalid point is a row with outcome INVALID.
    """
    csv_text, stats_text = _core.sweep_files(sweep, jobs=jobs, robots=robots)
    return sweep_table(csv_text), json.loads(stats_text)
