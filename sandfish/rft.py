"""Granular resistive force theory (RFT) of a sinusoidal sand-swimmer (paper section 3, 5.1).

The body is a square cross-section tube of height ``b`` and arc length ``L`` carrying a single
period (xi = 1) travelling sine wave ``y = A sin(2 pi (x + v_w t) / lambda)`` (eq. 2.1). As in the
paper, an element at phase ``u = 2 pi (x + v_w t) / lambda`` has axis angle ``theta`` with
``tan theta = 2 pi (A/lambda) cos u`` (eq. 3.2) and velocity ``(v_x, v_w tan theta)`` (eq. 3.3):
the body advances at ``v_x = eta v_w`` without lateral recoil or yaw. The angle between velocity
and axis is ``psi = atan(v_y / v_x) - theta`` (eq. 3.4).

The time-averaged forward force (eq. 3.5) is the side stresses integrated along the body plus the
cycle-averaged force on the leading end cap (the head)::

    F_x(eta) = s_T b lambda <(P_perp |sin theta| - P_par cos theta) / cos theta>_u
               + h (A_head / A_cap,ref) <-F_n(psi) cos theta + F_s(psi) |sin theta|>_u

with ``<.>_u`` the mean over one period of phase, ``s_T`` the thrust scale (the paper's 0.5
scaling of the net force on each body element, section 5) and ``h`` the head-drag factor (1: flat
head, the paper's maximum head drag; 0.3: the upper RFT bound, "30 per cent of the maximum head
drag", for the tapered head). ``F_n`` is the cap force normal to the cap face (along the body
axis), ``F_s`` the cap force in the face plane (see :mod:`sandfish.media`). Setting F_x = 0 gives
eta. The integrand depends on the phase only through ``|cos u|``, so averages over a quarter
period suffice; we use Gauss-Legendre quadrature there (the integrand is smooth on it).

All forces are at the medium's reference depth; every term scales linearly with depth, so eta is
depth independent.
"""

from __future__ import annotations

import dataclasses
import math
from functools import lru_cache

import numpy as np
from scipy import optimize

from sandfish.media import TABLE_S2, Medium, RegionCoefficients, get_medium
from sandfish.validation import check_choice, check_in_range, check_positive

__all__ = [
    "SQUARE_TUBE_LENGTH_M",
    "SQUARE_TUBE_HEIGHT_M",
    "SQUARE_TUBE_WIDTH_M",
    "RFTResult",
    "arc_length_ratio",
    "net_forward_force",
    "wave_efficiency",
    "speed_per_cycle",
    "solve",
    "curve",
    "optimal_a_over_lambda",
    "analytic_wave_efficiency",
    "REGION_BOUNDS",
]

# Ref: table S1 (sandfish, simulation column) and section 3: the RFT body is a square tube of
# the simulated sandfish's length, with height = width = b = 1.6 cm.
SQUARE_TUBE_LENGTH_M = 0.12
SQUARE_TUBE_HEIGHT_M = 0.016
SQUARE_TUBE_WIDTH_M = 0.016

# Ref: section 5.1: region 2 is 0.05 < A/lambda < 0.15; region 3 is A/lambda > 0.15.
REGION_BOUNDS = {1: (0.0, 0.05), 2: (0.05, 0.15), 3: (0.15, 0.6)}

_N_QUAD = 48
_ETA_MIN = 1e-9
_ETA_MAX = 1.0 - 1e-12


@lru_cache(maxsize=4)
def _quarter_period_nodes(n: int = _N_QUAD) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes on u in [0, pi/2] and weights normalised to a mean (sum = 1)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return (x + 1.0) * (math.pi / 4), w / 2.0


def _check_a_over_lambda(a_over_lambda) -> np.ndarray:
    return check_in_range("a_over_lambda", a_over_lambda, 0.0, 1.0, lo_open=True, hi_open=True)


def arc_length_ratio(a_over_lambda) -> np.ndarray:
    """L / lambda: arc length of one period of the sine over its wavelength (dimensionless)."""
    a = _check_a_over_lambda(a_over_lambda)
    u, w = _quarter_period_nodes()
    k = 2 * math.pi * a[..., None] * np.cos(u)
    return np.sum(w * np.sqrt(1.0 + k * k), axis=-1)


def _element_kinematics(eta: float, a: float):
    """Axis angle theta (>= 0 on the quarter period), sin, cos and psi at the quadrature nodes."""
    u, w = _quarter_period_nodes()
    theta = np.arctan(2 * math.pi * a * np.cos(u))
    s, c = np.sin(theta), np.cos(theta)
    # psi = atan(v_y/v_x) - theta with v_y = v_w tan(theta), v_x = eta v_w (eqs. 3.3, 3.4),
    # written without the difference of angles: tan(psi) = (1-eta) s c / (eta c^2 + s^2).
    psi = np.arctan2((1.0 - eta) * s * c, eta * c * c + s * s)
    return w, s, c, psi


def net_forward_force(eta: float, a_over_lambda: float, medium: Medium, *, head_drag: float = 1.0,
                      thrust_scale: float = 1.0, body_length: float = SQUARE_TUBE_LENGTH_M,
                      body_height: float = SQUARE_TUBE_HEIGHT_M,
                      head_area: float = SQUARE_TUBE_HEIGHT_M * SQUARE_TUBE_WIDTH_M) -> float:
    """Cycle-averaged forward force F_x (N, at the reference depth) of eq. 3.5 at wave efficiency
    ``eta``. Positive means net thrust. Inputs are not range-checked here (hot inner loop)."""
    w, s, c, psi = _element_kinematics(eta, a_over_lambda)
    p_perp, p_par = medium.side_stresses(psi)
    wavelength = body_length / float(arc_length_ratio(a_over_lambda))
    body = thrust_scale * body_height * wavelength * np.sum(w * (p_perp * s - p_par * c) / c)
    f_normal, f_shear = medium.cap_forces(psi)
    head = head_drag * (head_area / medium.rod.cap_area) * np.sum(w * (f_shear * s - f_normal * c))
    return float(body + head)


@dataclasses.dataclass(frozen=True)
class RFTResult:
    """RFT prediction at one A/lambda.

    Attributes:
      a_over_lambda: amplitude over wavelength.
      eta: wave efficiency v_x / (f lambda); 0 where no forward solution exists.
      speed_per_cycle: v_x / (f L), body lengths per cycle (= eta lambda / L).
      wavelength_over_length: lambda / L for a body of fixed arc length L.
      medium, head_drag, thrust_scale: the inputs.
    """

    a_over_lambda: float
    eta: float
    speed_per_cycle: float
    wavelength_over_length: float
    medium: str
    head_drag: float
    thrust_scale: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _solve_eta(a: float, medium: Medium, **kw) -> float:
    def f(eta):
        return net_forward_force(eta, a, medium, **kw)

    if f(_ETA_MIN) <= 0.0:
        return 0.0  # no thrust even when standing still: no forward solution
    if f(_ETA_MAX) >= 0.0:
        return 1.0  # cannot happen for P_par(0) > 0, kept for user media without drag
    return float(optimize.brentq(f, _ETA_MIN, _ETA_MAX, xtol=1e-13, rtol=1e-13))


def _check_common(medium, head_drag, thrust_scale, body_length, body_height, body_width):
    medium = get_medium(medium)
    check_positive("head_drag", head_drag, allow_zero=True)
    check_positive("thrust_scale", thrust_scale)
    check_positive("body_length", body_length, unit="m")
    check_positive("body_height", body_height, unit="m")
    check_positive("body_width", body_width, unit="m")
    return medium


def solve(a_over_lambda: float, medium: str | Medium = "glass-3mm-lp", *, head_drag: float = 1.0,
          thrust_scale: float = 1.0, body_length: float = SQUARE_TUBE_LENGTH_M,
          body_height: float = SQUARE_TUBE_HEIGHT_M,
          body_width: float = SQUARE_TUBE_WIDTH_M) -> RFTResult:
    """Solve eq. 3.5 for eta at one A/lambda (xi = 1) and return the full :class:`RFTResult`.

    Args:
      a_over_lambda: in (0, 1).
      medium: preset name or :class:`~sandfish.media.Medium`.
      head_drag: factor on the leading end-cap force, >= 0 (1 = flat head, 0.3 = tapered bound).
      thrust_scale: factor on the net force of each body element (not the head), > 0.
      body_length, body_height, body_width: the square tube (m); the head area is height x width.
    """
    a = float(_check_a_over_lambda(a_over_lambda))
    med = _check_common(medium, head_drag, thrust_scale, body_length, body_height, body_width)
    eta = _solve_eta(a, med, head_drag=head_drag, thrust_scale=thrust_scale,
                     body_length=body_length, body_height=body_height,
                     head_area=body_height * body_width)
    ratio = float(arc_length_ratio(a))
    return RFTResult(a_over_lambda=a, eta=eta, speed_per_cycle=eta / ratio,
                     wavelength_over_length=1.0 / ratio, medium=med.name,
                     head_drag=float(head_drag), thrust_scale=float(thrust_scale))


def wave_efficiency(a_over_lambda, medium: str | Medium = "glass-3mm-lp", *,
                    head_drag: float = 1.0, thrust_scale: float = 1.0,
                    body_length: float = SQUARE_TUBE_LENGTH_M,
                    body_height: float = SQUARE_TUBE_HEIGHT_M,
                    body_width: float = SQUARE_TUBE_WIDTH_M):
    """RFT wave efficiency eta = v_x / (f lambda) at ``a_over_lambda`` (scalar or array), xi = 1.

    Returns a float for a scalar input, else an array of the input's shape. 0 where no forward
    solution exists. See :func:`solve` for the arguments.
    """
    a = _check_a_over_lambda(a_over_lambda)
    med = _check_common(medium, head_drag, thrust_scale, body_length, body_height, body_width)
    kw = dict(head_drag=head_drag, thrust_scale=thrust_scale, body_length=body_length,
              body_height=body_height, head_area=body_height * body_width)
    out = np.array([_solve_eta(float(x), med, **kw) for x in a.ravel()]).reshape(a.shape)
    return float(out) if out.ndim == 0 else out


def speed_per_cycle(a_over_lambda, medium: str | Medium = "glass-3mm-lp", **kwargs):
    """Body lengths travelled per wave cycle, v_x / (f L) = eta lambda / L (section 6)."""
    eta = wave_efficiency(a_over_lambda, medium, **kwargs)
    out = eta / arc_length_ratio(a_over_lambda)
    return float(out) if np.ndim(out) == 0 else out


def curve(a_values, medium: str | Medium = "glass-3mm-lp", **kwargs) -> dict[str, np.ndarray]:
    """eta, speed per cycle and lambda/L over an array of A/lambda (figures 6a and 7a)."""
    a = np.atleast_1d(_check_a_over_lambda(a_values))
    eta = np.atleast_1d(wave_efficiency(a, medium, **kwargs))
    ratio = arc_length_ratio(a)
    return {"a_over_lambda": a, "eta": eta, "speed_per_cycle": eta / ratio,
            "wavelength_over_length": 1.0 / ratio}


def optimal_a_over_lambda(medium: str | Medium = "glass-3mm-lp", *, bounds=(0.02, 0.6),
                          **kwargs) -> tuple[float, float]:
    """The A/lambda that maximises speed per cycle, and that maximum (bl/cycle).

    A coarse grid over ``bounds`` brackets the maximum, a bounded scalar search refines it.
    """
    lo, hi = (float(b) for b in bounds)
    _check_a_over_lambda([lo, hi])
    if not lo < hi:
        raise ValueError(f"bounds must satisfy lo < hi, got {bounds!r}")
    grid = np.linspace(lo, hi, 60)
    spc = speed_per_cycle(grid, medium, **kwargs)
    i = int(np.argmax(spc))
    a_lo, a_hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = optimize.minimize_scalar(lambda a: -speed_per_cycle(a, medium, **kwargs),
                                   bounds=(a_lo, a_hi), method="bounded",
                                   options={"xatol": 1e-6})
    return float(res.x), float(-res.fun)


def analytic_wave_efficiency(a_over_lambda, region: int,
                             coefficients: dict[int, RegionCoefficients] | None = None):
    """Approximate analytic eta of section 5.1 in ``region`` 1, 2 or 3 (no head drag).

    Region 1 (eq. 5.2): eta = 2 pi^2 (C_Sperp / C_par - 1) (A/lambda)^2.
    Region 2 (eq. 5.4, supplement eq. 13): eta = 1 / ((C_Spar - 4 C_Sperp A/lambda)
    / (16 C_perp (A/lambda)^2) + 1).
    Region 3 (eq. 5.6): eta = 1 - 4 C_Spar / (4 C_perp - C_par (A/lambda)^-1).
    ``coefficients`` default to table S2 (3 mm glass, loosely packed), in Pa; only ratios enter.
    """
    check_choice("region", region, (1, 2, 3))
    a = _check_a_over_lambda(a_over_lambda)
    c = (coefficients or TABLE_S2)[region]
    if region == 1:
        eta = 2 * math.pi**2 * (c.cs_perp / c.c_par - 1.0) * a**2
    elif region == 2:
        eta = 1.0 / ((c.cs_par - 4 * c.cs_perp * a) / (16 * c.c_perp * a**2) + 1.0)
    else:
        eta = 1.0 - 4 * c.cs_par / (4 * c.c_perp - c.c_par / a)
    return float(eta) if np.ndim(eta) == 0 else eta
