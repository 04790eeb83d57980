"""Boundary checks: bad input raises ValueError naming the parameter, its value and the range."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["check_in_range", "check_positive", "check_choice"]


def _fmt_interval(lo, hi, lo_open, hi_open) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open or math.isinf(hi) else "]"
    left = "(" if lo_open or math.isinf(lo) else left
    return f"{left}{lo:g}, {hi:g}{right}"


def check_in_range(name: str, value, lo: float = -math.inf, hi: float = math.inf, *,
                   lo_open: bool = False, hi_open: bool = False, unit: str = "") -> np.ndarray:
    """Return ``value`` as a float array after checking every element lies in the interval.

    Raises ValueError such as ``a_over_lambda must lie in (0, 1), got 1.2``.
    """
    arr = np.asarray(value, dtype=float)
    suffix = f" {unit}" if unit else ""
    bad = ~np.isfinite(arr)
    bad |= (arr <= lo) if lo_open else (arr < lo)
    bad |= (arr >= hi) if hi_open else (arr > hi)
    if np.any(bad):
        first = arr[bad].ravel()[0] if arr.ndim else arr.item()
        raise ValueError(f"{name} must lie in {_fmt_interval(lo, hi, lo_open, hi_open)}{suffix}, "
                         f"got {first:g}")
    return arr


def check_positive(name: str, value, *, allow_zero: bool = False, unit: str = "") -> float:
    """Return ``value`` as float after checking it is finite and > 0 (or >= 0)."""
    arr = check_in_range(name, value, 0.0, math.inf, lo_open=not allow_zero, unit=unit)
    return float(arr) if arr.ndim == 0 else arr


def check_choice(name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``; otherwise raise naming the allowed values."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(str, choices))}, got {value!r}")
    return value
