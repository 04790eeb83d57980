"""Gaits and body shapes: eq. 4.1 (sandfish), eq. 4.2 (robot), midlines and sinusoid fits.

Everything is in SI units and radians, and vectorised over time: a gait function called with
``t`` of shape ``S`` returns joint angles of shape ``S + (N - 1,)``.

Conventions (the model contract of ``docs/architecture.md``):

* Segments are numbered from the head, ``0 .. N-1``; joint ``j`` (``0 .. N-2``) joins segment
  ``j`` (parent) to segment ``j + 1`` (child). A positive joint angle turns the child
  counter-clockwise about +z relative to its parent, so the heading of segment ``j + 1`` is the
  heading of segment ``j`` plus ``q_j``.
* The body swims toward +x; a segment's heading is the direction from its tail end to its head
  end. Arc positions ``s`` are measured from the snout tip along the body.

Eq. 4.1 (Maladen et al. 2011, section 4.1), generalised to ``xi`` periods on the body. The
segment headings follow the tangent angle of a travelling sinusoid ``y = A sin(2 pi (x + v_w t) /
lambda)`` (eq. 2.1), sampled at the segment centres by *arc length*::

    theta(s, t) = atan[ (2 pi A / lambda) cos(2 pi xi x / l + 2 pi f t) ],  x = l - s,

with ``x`` the arc length from the tail tip (as in the paper) and ``l`` the body length; the joint
angle is ``beta_j = theta(s_{j+1}) - theta(s_j)``. Because the phase advances with arc length,
not with the projected ``x``, the body is close to, but not exactly, a sinusoid: fitting one (as
the paper did for the animal) returns an ``A/lambda`` a few per cent off the commanded value.

Eq. 4.2 (section 4.2): ``beta_i = beta_0 xi sin(2 pi xi i / N - 2 pi f t)`` for the paper's joint
``i = 1 .. N-1`` between segments ``i`` and ``i + 1`` counted from 1 at the head; our joint ``j``
is the paper's ``i = j + 1``. ``N`` is the number of segments. Both waves travel from head to tail.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import optimize

__all__ = [
    "SinusoidFit",
    "CycleFit",
    "sandfish_joint_angles",
    "sandfish_joint_velocities",
    "robot_joint_angles",
    "robot_joint_velocities",
    "robot_beta0_for",
    "midline",
    "fit_sinusoid",
    "fit_cycle",
    "robot_form_deviation",
]

# Points sampled along a body's polyline for a shape fit: at least this many in all, so that a
# 7-segment robot is fitted as the curve it is, not as 8 vertices.
_FIT_POINTS = 120
# Phases per cycle at which the body shape is fitted (cycle means and ranges).
_CYCLE_PHASES = 64


# --- argument checks ----------------------------------------------------------------------------

def _finite(name: str, value, low: float = -math.inf, high: float = math.inf,
            low_open: bool = False) -> float:
    """Return ``value`` as float; ValueError naming ``name`` unless finite and in range."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    below = v <= low if low_open else v < low
    if not math.isfinite(v) or below or v > high:
        lo = "(" if low_open else "["
        raise ValueError(f"{name} must lie in {lo}{low:g}, {high:g}], got {value!r}")
    return v


def _n_segments(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n_segments must be an integer >= 2, got {n!r}")
    return int(n)


def _times(t) -> np.ndarray:
    arr = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError("t must be finite (seconds)")
    return arr


def _gait_args(a_over_lambda, frequency, n_segments, xi):
    a = _finite("a_over_lambda", a_over_lambda, 0.0, 10.0)
    f = _finite("frequency", frequency, 0.0, 1e3)
    n = _n_segments(n_segments)
    x = _finite("xi", xi, 0.0, 20.0, low_open=True)
    return a, f, n, x


# --- eq. 4.1: the sandfish ----------------------------------------------------------------------

def _sandfish_phase(t, frequency, n_segments, xi):
    """Phase of eq. 4.1 at every segment centre: shape ``t.shape + (N,)``."""
    centres = (np.arange(n_segments) + 0.5) / n_segments  # arc from the snout, in body lengths
    from_tail = 1.0 - centres  # x_i / l of eq. 4.1
    return 2.0 * math.pi * xi * from_tail + 2.0 * math.pi * frequency * t[..., None]


def sandfish_joint_angles(t, a_over_lambda: float, frequency: float, n_segments: int = 50,
                          xi: float = 1.0) -> np.ndarray:
    """Joint angles of eq. 4.1 (rad), shape ``t.shape + (N - 1,)``.

    Args:
      t: time(s), s.
      a_over_lambda: commanded amplitude to wavelength ratio, in [0, 10].
      frequency: undulation frequency f, Hz, in [0, 1000].
      n_segments: equal-length segments N >= 2 (the model has 50).
      xi: periods on the body, in (0, 20].
    """
    a, f, n, x = _gait_args(a_over_lambda, frequency, n_segments, xi)
    phase = _sandfish_phase(_times(t), f, n, x)
    theta = np.arctan(2.0 * math.pi * a * np.cos(phase))
    return np.diff(theta, axis=-1)


def sandfish_joint_velocities(t, a_over_lambda: float, frequency: float, n_segments: int = 50,
                              xi: float = 1.0) -> np.ndarray:
    """Analytic time derivative of :func:`sandfish_joint_angles`, rad/s."""
    a, f, n, x = _gait_args(a_over_lambda, frequency, n_segments, xi)
    phase = _sandfish_phase(_times(t), f, n, x)
    k = 2.0 * math.pi * a
    c = np.cos(phase)
    dtheta = -k * np.sin(phase) * (2.0 * math.pi * f) / (1.0 + (k * c) ** 2)
    return np.diff(dtheta, axis=-1)


# --- eq. 4.2: the robot -------------------------------------------------------------------------

def _robot_args(beta_0, xi, frequency, n_segments):
    b = _finite("beta_0", beta_0, 0.0, math.pi)
    x = _finite("xi", xi, 0.0, 20.0, low_open=True)
    f = _finite("frequency", frequency, 0.0, 1e3)
    n = _n_segments(n_segments)
    return b, x, f, n


def _robot_phase(t, xi, frequency, n_segments):
    i = np.arange(1, n_segments)  # the paper's joint index, 1 at the head
    return 2.0 * math.pi * xi * i / n_segments - 2.0 * math.pi * frequency * t[..., None]


def robot_joint_angles(t, beta_0: float, xi: float, frequency: float,
                       n_segments: int = 7) -> np.ndarray:
    """Joint angles of eq. 4.2 (rad), shape ``t.shape + (N - 1,)``.

    Args:
      t: time(s), s.
      beta_0: angular amplitude, rad in [0, pi]; the joint amplitude is ``beta_0 * xi``.
      xi: periods on the body, in (0, 20].
      frequency: Hz, in [0, 1000].
      n_segments: N >= 2.
    """
    b, x, f, n = _robot_args(beta_0, xi, frequency, n_segments)
    return b * x * np.sin(_robot_phase(_times(t), x, f, n))


def robot_joint_velocities(t, beta_0: float, xi: float, frequency: float,
                           n_segments: int = 7) -> np.ndarray:
    """Analytic time derivative of :func:`robot_joint_angles`, rad/s."""
    b, x, f, n = _robot_args(beta_0, xi, frequency, n_segments)
    return -b * x * 2.0 * math.pi * f * np.cos(_robot_phase(_times(t), x, f, n))


# --- midlines and fits --------------------------------------------------------------------------

def midline(joint_angles, segment_lengths, points_per_segment: int = 1,
            head_angle: float = 0.0) -> np.ndarray:
    """Body midline from joint angles: points from the snout tip to the tail tip.

    The snout tip sits at the origin and the head segment points along ``head_angle`` (rad from
    +x), so the body trails toward -x for ``head_angle = 0``. Each segment is a straight piece of
    its length; ``points_per_segment`` points are placed per segment (evenly in arc length), plus
    the tail tip.

    Args:
      joint_angles: shape ``(..., N - 1)``, rad.
      segment_lengths: shape ``(N,)``, m, all > 0.
      points_per_segment: >= 1.
      head_angle: heading of segment 0, rad.

    Returns:
      Points, shape ``(..., N * points_per_segment + 1, 2)``, m.
    """
    q = np.asarray(joint_angles, dtype=float)
    lengths = np.asarray(segment_lengths, dtype=float)
    if lengths.ndim != 1 or lengths.size < 2 or not np.all(np.isfinite(lengths)) \
            or np.any(lengths <= 0):
        raise ValueError(f"segment_lengths must be N >= 2 finite values > 0 m, got {lengths!r}")
    if q.shape[-1:] != (lengths.size - 1,):
        raise ValueError(f"joint_angles must have shape (..., {lengths.size - 1}) for "
                         f"{lengths.size} segments, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("joint_angles must be finite (rad)")
    if isinstance(points_per_segment, bool) or not isinstance(points_per_segment, int) \
            or points_per_segment < 1:
        raise ValueError(f"points_per_segment must be an integer >= 1, got {points_per_segment!r}")
    head = _finite("head_angle", head_angle)
    zeros = np.zeros(q.shape[:-1] + (1,))
    heading = head + np.concatenate([zeros, np.cumsum(q, axis=-1)], axis=-1)  # (..., N)
    # Walking tail-ward means going against each segment's heading.
    step = -np.stack([np.cos(heading), np.sin(heading)], axis=-1) * lengths[:, None]
    frac = np.arange(points_per_segment) / points_per_segment
    pieces = step[..., :, None, :] * frac[:, None]  # (..., N, P, 2)
    starts = np.concatenate([np.zeros(step.shape[:-2] + (1, 2)),
                             np.cumsum(step, axis=-2)], axis=-2)  # (..., N + 1, 2)
    inner = starts[..., :-1, None, :] + pieces
    inner = inner.reshape(q.shape[:-1] + (-1, 2))
    return np.concatenate([inner, starts[..., -1:, :]], axis=-2)


class SinusoidFit(NamedTuple):
    """Least-squares sinusoid ``y = A sin(2 pi x / lambda + phi) + c`` fitted to a midline.

    ``x`` runs along the line joining the end points (tail tip to snout tip, the paper's section 2
    convention), ``y`` normal to it. ``xi`` is the end-to-end distance over ``lambda``.

    Attributes:
      amplitude: A, m (>= 0).
      wavelength: lambda, m (``inf`` for a straight body, whose amplitude is 0).
      xi: periods on the body.
      residual: RMS of the lateral residual, m.
    """

    amplitude: float
    wavelength: float
    xi: float
    residual: float

    @property
    def a_over_lambda(self) -> float:
        return 0.0 if math.isinf(self.wavelength) else self.amplitude / self.wavelength


def _sinusoid_normal(x, y, k):
    """Batched least squares of y = a sin kx + b cos kx + c.

    ``x``, ``y``: (B, M); ``k``: (B, G). Returns coefficients (B, G, 3) and residual sums of
    squares (B, G), from the 3 x 3 normal equations of every (curve, wavenumber) pair.
    """
    m = x.shape[1]
    kx = k[..., None] * x[:, None, :]  # (B, G, M)
    s, c = np.sin(kx), np.cos(kx)
    ss = np.einsum("bgm,bgm->bg", s, s)
    sc = np.einsum("bgm,bgm->bg", s, c)
    s1, c1 = s.sum(axis=-1), c.sum(axis=-1)
    gram = np.empty(k.shape + (3, 3))
    gram[..., 0, 0], gram[..., 0, 1], gram[..., 0, 2] = ss, sc, s1
    gram[..., 1, 0], gram[..., 1, 1], gram[..., 1, 2] = sc, m - ss, c1
    gram[..., 2, 0], gram[..., 2, 1], gram[..., 2, 2] = s1, c1, m
    rhs = np.stack([np.matmul(s, y[:, :, None])[..., 0], np.matmul(c, y[:, :, None])[..., 0],
                    np.broadcast_to(y.sum(axis=1)[:, None], k.shape)], axis=-1)
    coef = np.linalg.solve(gram, rhs[..., None])[..., 0]
    cost = np.sum(y**2, axis=1)[:, None] - np.einsum("bgi,bgi->bg", coef, rhs)
    return coef, cost


# Wavelength search: periods on the end-to-end length from 0.2 to 5 on a log grid (5.5 % steps),
# then rounds of local refinement, each shrinking the bracket fourfold, to a relative precision
# below 1e-6 in the wavelength.
_GRID = np.geomspace(0.2, 5.0, 61)
_REFINE_POINTS = 9
_REFINE_ROUNDS = 10


def _fit_batch(p: np.ndarray) -> list[SinusoidFit]:
    """Fit a sinusoid to each of B midlines ``p`` (B, M, 2); see :func:`fit_sinusoid`."""
    chord = p[:, 0] - p[:, -1]
    span = np.hypot(chord[:, 0], chord[:, 1])
    if np.any(span <= 0.0):
        raise ValueError("points: the end points coincide, so the body axis is undefined")
    ex = chord / span[:, None]
    ey = np.stack([-ex[:, 1], ex[:, 0]], axis=1)
    rel = p - p[:, -1:, :]
    x = np.einsum("bmi,bi->bm", rel, ex)
    y = np.einsum("bmi,bi->bm", rel, ey)
    straight = np.ptp(y, axis=1) <= 1e-12 * np.maximum(span, np.ptp(x, axis=1))
    k = 2.0 * np.pi / span[:, None] * _GRID[None, :]
    rows = np.arange(p.shape[0])
    _, cost = _sinusoid_normal(x, y, k)
    best = np.argmin(cost, axis=1)
    lo = k[rows, np.maximum(best - 1, 0)]
    hi = k[rows, np.minimum(best + 1, k.shape[1] - 1)]
    for _ in range(_REFINE_ROUNDS):
        k = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, _REFINE_POINTS)[None, :]
        _, cost = _sinusoid_normal(x, y, k)
        best = np.argmin(cost, axis=1)
        lo = k[rows, np.maximum(best - 1, 0)]
        hi = k[rows, np.minimum(best + 1, _REFINE_POINTS - 1)]
    k_best = k[rows, best]
    coef, cost = _sinusoid_normal(x, y, k_best[:, None])
    fits = []
    for b in range(p.shape[0]):
        if straight[b]:
            fits.append(SinusoidFit(0.0, math.inf, 0.0, float(np.sqrt(np.mean(y[b] ** 2)))))
            continue
        wavelength = 2.0 * math.pi / float(k_best[b])
        amplitude = float(np.hypot(coef[b, 0, 0], coef[b, 0, 1]))
        residual = float(np.sqrt(max(float(cost[b, 0]), 0.0) / y.shape[1]))
        fits.append(SinusoidFit(amplitude, wavelength, float(span[b]) / wavelength, residual))
    return fits


def _check_points(points, batch: bool) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    want = 3 if batch else 2
    if p.ndim != want or p.shape[-1] != 2 or p.shape[-2] < 5:
        shape = "(K, M >= 5, 2)" if batch else "(M >= 5, 2)"
        raise ValueError(f"points must have shape {shape}, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points must be finite (m)")
    return p


def fit_sinusoid(points) -> SinusoidFit:
    """Fit a sinusoid to a midline (least squares in amplitude, wavelength, phase and offset).

    Args:
      points: shape ``(M, 2)`` with M >= 5, m, ordered along the body (either direction).

    The wavelength is searched over 0.2 to 5 periods on the end-to-end length (a log grid, then
    rounds of local refinement); amplitude, phase and offset are linear and solved exactly at
    each wavelength. Deterministic: no random starts.
    """
    return _fit_batch(_check_points(points, batch=False)[None])[0]


class CycleFit(NamedTuple):
    """Sinusoid fits of a body shape at phases evenly spread over one gait cycle.

    Attributes (arrays of shape ``(K,)``, one per phase):
      a_over_lambda: fitted A/lambda.
      xi: fitted periods on the body.
      relative_residual: RMS lateral residual over the fitted amplitude.
    """

    a_over_lambda: np.ndarray
    xi: np.ndarray
    relative_residual: np.ndarray


def fit_cycle(joint_angles, segment_lengths) -> CycleFit:
    """Fit a sinusoid to the midline at each row of ``joint_angles`` (shape ``(K, N - 1)``).

    The polyline is sampled with at least 120 points so that few-segment bodies are fitted as
    the piecewise-straight curve they are.
    """
    q = np.asarray(joint_angles, dtype=float)
    if q.ndim != 2:
        raise ValueError(f"joint_angles must have shape (K, N - 1), got {q.shape}")
    lengths = np.asarray(segment_lengths, dtype=float)
    per = max(1, math.ceil(_FIT_POINTS / max(lengths.size, 1)))
    lines = _check_points(midline(q, lengths, points_per_segment=per), batch=True)
    fits = _fit_batch(lines)
    a_l = np.array([f.a_over_lambda for f in fits])
    xi = np.array([f.xi for f in fits])
    rel = np.array([f.residual / f.amplitude if f.amplitude > 0 else 0.0 for f in fits])
    return CycleFit(a_l, xi, rel)


def _cycle_times(frequency: float = 1.0, phases: int = _CYCLE_PHASES) -> np.ndarray:
    return np.arange(phases) / (phases * frequency)


def _robot_cycle(beta_0, xi, n_segments, phases=_CYCLE_PHASES) -> CycleFit:
    q = robot_joint_angles(_cycle_times(1.0, phases), beta_0, xi, 1.0, n_segments)
    return fit_cycle(q, np.ones(n_segments))


def robot_beta0_for(a_over_lambda: float, xi: float = 1.0, n_segments: int = 7) -> float:
    """The eq. 4.2 amplitude ``beta_0`` (rad) whose body shape fits ``a_over_lambda`` on average.

    For each candidate ``beta_0`` the midline of the N equal segments is fitted with a sinusoid at
    64 phases over a cycle; ``beta_0`` is solved (Brent's method) so that the cycle mean of the
    fitted A/lambda equals the target. The shape is scale free, so segment length does not enter.

    Args:
      a_over_lambda: target, in (0, 0.6] (the paper's range; larger waves fold the body).
      xi: periods on the body, in (0, 3].
      n_segments: N >= 3 (two segments have no wave).

    Raises:
      ValueError: out-of-range arguments, or a target that no beta_0 in (0, pi/xi] reaches.
    """
    target = _finite("a_over_lambda", a_over_lambda, 0.0, 0.6, low_open=True)
    x = _finite("xi", xi, 0.0, 3.0, low_open=True)
    n = _n_segments(n_segments)
    if n < 3:
        raise ValueError(f"n_segments must be >= 3 for a travelling wave, got {n_segments!r}")

    def mismatch(b):
        return float(np.mean(_robot_cycle(b, x, n).a_over_lambda)) - target

    hi = min(math.pi, math.pi / x)
    grid = np.geomspace(1e-3 * hi, hi, 16)
    values = [mismatch(b) for b in grid]
    for j in range(1, grid.size):
        if values[j - 1] < 0.0 <= values[j]:
            return float(optimize.brentq(mismatch, grid[j - 1], grid[j], xtol=1e-10))
    raise ValueError(
        f"a_over_lambda = {target!r} is not reached by any beta_0 in (0, {hi:.3g}] rad at "
        f"xi = {x!r}, n_segments = {n}")


def robot_form_deviation(a_over_lambda: float, xi: float = 1.0, n_segments: int = 7,
                         beta_0: float | None = None) -> dict:
    """How far the N-segment robot's spatial form is from the target sinusoid over a cycle.

    With ``beta_0`` from :func:`robot_beta0_for` (unless given), the body shape is fitted at 64
    phases. Returns a dict of floats: ``beta_0`` (rad), ``mean``, ``min`` and ``max`` of the
    fitted A/lambda, ``max_relative_deviation`` = max |fitted / target - 1| over the cycle (the
    paper's "as much as 30 % at A/lambda = 0.2 with N = 7", section 4.2), ``xi_mean`` and
    ``shape_residual`` = the cycle mean of the RMS lateral residual over the fitted amplitude.
    """
    target = _finite("a_over_lambda", a_over_lambda, 0.0, 0.6, low_open=True)
    b = robot_beta0_for(target, xi, n_segments) if beta_0 is None else beta_0
    fit = _robot_cycle(b, xi, n_segments)
    return {
        "beta_0": float(b),
        "mean": float(np.mean(fit.a_over_lambda)),
        "min": float(np.min(fit.a_over_lambda)),
        "max": float(np.max(fit.a_over_lambda)),
        "max_relative_deviation": float(np.max(np.abs(fit.a_over_lambda / target - 1.0))),
        "xi_mean": float(np.mean(fit.xi)),
        "shape_residual": float(np.mean(fit.relative_residual)),
    }
