"""Numbers derived from sweep rows as the paper derived them: slopes, peak fits, selections.

Every function takes rows (dicts, as :func:`~sandfish.experiments.runner.run_sweep` returns
them) and returns plain floats, so figures and REPRODUCTION.md use the same numbers.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["select", "series", "slope_through_origin", "linear_r2", "cubic_peak",
           "plateau_onset"]


def select(rows: list[dict], **where) -> list[dict]:
    """The rows whose values equal every ``key=value`` given (floats compared exactly)."""
    return [r for r in rows if all(r.get(k) == v for k, v in where.items())]


def series(rows: list[dict], x: str, y: str, **where) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) arrays of the selected rows, sorted by x."""
    sel = sorted(select(rows, **where), key=lambda r: r[x])
    return (np.array([r[x] for r in sel], dtype=float),
            np.array([r[y] for r in sel], dtype=float))


def slope_through_origin(x, y) -> float:
    """Least-squares slope of y = k x (the paper's eta as the slope of v_x / lambda vs f)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0:
        return math.nan
    return float(np.dot(x, y) / np.dot(x, x))


def linear_r2(x, y) -> float:
    """R^2 of the least-squares straight line through (x, y) (is v_x linear in f?)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 3:
        return math.nan
    coef = np.polyfit(x, y, 1)
    resid = y - np.polyval(coef, x)
    total = np.sum((y - y.mean()) ** 2)
    return float(1.0 - np.sum(resid**2) / total) if total > 0 else math.nan


def cubic_peak(x, y, half_width: float = 0.08) -> tuple[float, float]:
    """(x, y) of the maximum of a third-order polynomial fitted around the largest sample.

    As the paper did (figure 7a, b captions): the samples within ``half_width`` of the largest
    one (at least the 4 nearest to it) are fitted with a cubic, and its maximum on their range
    is found on a fine grid. Fewer than 4 samples give the largest sample itself.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0:
        return math.nan, math.nan
    i = int(np.argmax(y))
    if x.size < 4:
        return float(x[i]), float(y[i])
    dist = np.abs(x - x[i])
    near = dist <= half_width + 1e-12
    if near.sum() < 4:
        near = np.zeros_like(near)
        near[np.argsort(dist, kind="stable")[:4]] = True
    xs, ys = x[near], y[near]
    coef = np.polyfit(xs, ys, 3)
    fine = np.linspace(xs.min(), xs.max(), 2001)
    val = np.polyval(coef, fine)
    j = int(np.argmax(val))
    return float(fine[j]), float(val[j])


def plateau_onset(x, y, fraction: float = 0.95) -> float:
    """The smallest x from which y stays at or above ``fraction`` of its last value."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0:
        return math.nan
    level = fraction * y[-1]
    onset = x[-1]
    for xi, yi in zip(x[::-1], y[::-1], strict=True):
        if yi < level:
            break
        onset = xi
    return float(onset)
