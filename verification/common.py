"""What the studies and benchmarks share: where results go, and the growth-exponent fit."""

from __future__ import annotations

from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def fit_exponent(ns, values, n_min=0):
    """Least-squares slope of log value against log N over the points with N >= n_min and a
    positive value (None with fewer than two such points)."""
    pts = np.array([(n, v) for n, v in zip(ns, values) if n >= n_min and v and v > 0], float)
    if len(pts) < 2:
        return None
    x, y = np.log(pts).T
    return float(np.polyfit(x, y, 1)[0])
