"""Granular media: the paper's constants, the rod-drag force laws and their depth scaling.

Every constant of Maladen et al. 2011 (J. R. Soc. Interface, electronic supplementary material)
that describes a granular medium lives here, once, in SI units. The paper's N/cm^2, cm and
g/cm^3 appear only in this module, converted once where they are typed in, each with its source.

Force laws (supplement eq. 20). On the reference rod (square cross-section, width = height = b,
length d), dragged with velocity at angle ``psi`` to its axis::

    F_perp(psi) = C_S sin(beta_0),  tan(beta_0) = gamma sin(psi)
    F_par(psi)  = C_F cos(psi) + C_L (1 - sin(psi))

``F_perp`` acts normal to the rod axis, ``F_par`` along it, both against the motion. For the end
cap, whose face is perpendicular to the rod axis, ``psi`` is replaced by ``pi/2 - psi``: the cap's
"perpendicular" force is then the one normal to the cap face (along the rod axis) and its
"parallel" force lies in the face plane (normal to the rod axis).

Depth: resistive forces grow linearly with depth below the free surface (paper section 7,
refs. 47-48) and vanish above it. The fits are forces at a reference depth; see
:data:`REFERENCE_DEPTH_M` for what we assume and why.

Speed: the paper's law is rate independent (below about 40 cm/s, section 5). :class:`RateLaw`
scales the normal (pressure) forces by ``1 + a Fr + b Fr^2`` with ``Fr = v_n / sqrt(g z)`` of the
speed normal to the surface, fitted to the project's DEM drags at 0.05-0.8 m/s and 1.5-3.5 cm
depth (:data:`DEM_RATE_LAW`).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence

import numpy as np
from scipy import optimize

__all__ = [
    "ForceFit",
    "RateLaw",
    "DEM_RATE_LAW",
    "DEM_RATE_LAW_TWO_TERM",
    "RATE_INDEPENDENT",
    "GRAVITY",
    "Grains",
    "Rod",
    "RegionCoefficients",
    "Medium",
    "FitReport",
    "MEDIA",
    "GRAINS",
    "REFERENCE_DEPTH_M",
    "get_medium",
    "medium_names",
    "fit_force_law",
    "medium_from_table",
    "medium_from_dict",
    "MAX_FIT_CONSTANT",
    "RESISTANCE_GRID_POINTS",
]

# --- unit conversions, used only where the paper's numbers are typed in -------------------------
_CM = 1e-2  # m per cm
_MM = 1e-3  # m per mm
_N_PER_CM2 = 1e4  # Pa per N/cm^2
_G_PER_CM3 = 1e3  # kg/m^3 per g/cm^3

# The supplement does not state the depth at which the table S3 rod-drag forces were measured.
# The only rod-drag depth it gives is that of the validation drag (figure S1: cylinder "immersed
# to a depth of 7.6 cm"), done in the same simulated bed, so we take 7.6 cm (depth of the rod's
# centre below the free surface) as the depth at which the fits hold. Wave efficiency does not
# depend on this choice (every force scales by the same factor); only absolute forces do.
REFERENCE_DEPTH_M = 7.6 * _CM  # Ref: supplement figure S1 caption

_FIT_KEYS = ("c_s", "c_f", "c_l", "gamma")
# Angles on which a fit's forces are checked to oppose the motion (plus F_par's exact minimum).
RESISTANCE_GRID_POINTS = 1001
# Largest |constant| of a ForceFit: table S3's are below 50 N; up to 1e100 the law's
# (gamma sin psi)^2 and every stress stay finite in double precision (overflow near 1e154).
MAX_FIT_CONSTANT = 1e100


def _check_psi(psi, name: str = "psi") -> np.ndarray:
    """Return psi as a float array, raising ValueError if any value lies outside [0, pi/2]."""
    arr = np.asarray(psi, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {psi!r}")
    tol = 1e-12
    if np.any(arr < -tol) or np.any(arr > math.pi / 2 + tol):
        bad = arr[(arr < -tol) | (arr > math.pi / 2 + tol)].ravel()[0]
        raise ValueError(f"{name} must lie in [0, pi/2] rad, got {bad!r}")
    return np.clip(arr, 0.0, math.pi / 2)


@dataclasses.dataclass(frozen=True)
class ForceFit:
    """The four constants of supplement eq. 20 for one surface of the reference rod.

    Attributes:
      c_s: C_S, newtons.
      c_f: C_F, newtons.
      c_l: C_L, newtons.
      gamma: dimensionless.
    """

    c_s: float
    c_f: float
    c_l: float
    gamma: float

    def __post_init__(self):
        for key in _FIT_KEYS:
            value = getattr(self, key)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise ValueError(f"ForceFit.{key} must be a real number (N, or dimensionless "
                                 f"for gamma), got {value!r}")
            if not (math.isfinite(value) and abs(value) <= MAX_FIT_CONSTANT):
                raise ValueError(f"ForceFit.{key} must be finite with |{key}| <= "
                                 f"{MAX_FIT_CONSTANT:g}, got {value!r}")

    def perpendicular(self, psi) -> np.ndarray:
        """F_perp(psi) in N: C_S sin(atan(gamma sin psi)). ``psi`` in rad, no range check."""
        g = self.gamma * np.sin(psi)
        return self.c_s * g / np.sqrt(1.0 + g * g)

    def parallel(self, psi) -> np.ndarray:
        """F_par(psi) in N: C_F cos psi + C_L (1 - sin psi). ``psi`` in rad, no range check."""
        return self.c_f * np.cos(psi) + self.c_l * (1.0 - np.sin(psi))

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.c_s, self.c_f, self.c_l, self.gamma)

    def resistance_problem(self, surface: str) -> str | None:
        """Why this fit is not resistive on ``surface`` ("side" or "cap"), or None if it is.

        Resistive: F_perp >= 0 and F_par >= 0 at every angle in [0, pi/2], so that the force
        opposes the motion. Exactly (eq. 20):

        - F_perp = C_S sin(atan(gamma sin psi)) >= 0 everywhere iff C_S >= 0 and gamma >= 0
          (the convention of eq. 20: beta_0 in [0, pi/2); a negative pair is refused too);
        - F_par = C_F cos psi + C_L (1 - sin psi) >= 0 everywhere iff C_F >= 0 (near
          psi = pi/2, F_par ~ C_F (pi/2 - psi)) and C_F + C_L >= 0 (its value at psi = 0; with
          C_F >= 0 and C_L < 0, F_par / (1 - sin psi) = C_F (1 + sin psi) / cos psi + C_L is
          smallest at psi = 0).

        The message gives the most negative force on :data:`RESISTANCE_GRID_POINTS` angles plus
        F_par's stationary point (tan psi = -C_L / C_F). For the cap the law's angle is
        pi/2 - psi (module docstring); the message gives psi, the angle of the velocity to the
        rod axis.
        """
        for key, label in (("c_s", "C_S"), ("gamma", "gamma")):
            if getattr(self, key) < 0:
                return (f"{surface} {label} is negative ({getattr(self, key):g}): eq. 20 needs "
                        "C_S >= 0 and gamma >= 0, so that F_perp = C_S sin(atan(gamma sin psi)) "
                        "opposes the motion")
        if self.c_f >= 0 and self.c_f + self.c_l >= 0:
            return None
        arg = np.linspace(0.0, math.pi / 2, RESISTANCE_GRID_POINTS)
        stationary = math.atan2(-self.c_l, self.c_f)  # F_par' = -C_F sin - C_L cos = 0
        extra = [a for a in (stationary, stationary + math.pi, stationary - math.pi)
                 if 0.0 <= a <= math.pi / 2]
        arg = np.concatenate([arg, extra])
        values = self.parallel(arg)
        i = int(np.argmin(values))
        psi = math.pi / 2 - arg[i] if surface == "cap" else arg[i]
        if values[i] < 0:
            where = f"is negative ({values[i]:.3g} N) at psi = {psi:.4g} rad"
        else:  # below round-off on the grid: C_F < 0 by a hair
            where = f"turns negative where the law's angle nears pi/2 (C_F = {self.c_f:g} < 0)"
        return (f"{surface} force F_par {where}: the force must oppose the motion (eq. 20 "
                f"needs C_F >= 0 and C_F + C_L >= 0; "
                f"C_S = {self.c_s:g}, C_F = {self.c_f:g}, C_L = {self.c_l:g}, "
                f"gamma = {self.gamma:g})")

    def is_zero(self) -> bool:
        """Whether both components vanish at every angle (C_S gamma = 0, C_F = C_L = 0)."""
        return (self.c_s == 0 or self.gamma == 0) and self.c_f == 0 and self.c_l == 0


@dataclasses.dataclass(frozen=True)
class Rod:
    """The square rod on which a force fit was measured. Lengths in metres."""

    width: float
    height: float
    length: float

    def __post_init__(self):
        for key in ("width", "height", "length"):
            value = getattr(self, key)
            if (isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)
                    or not (math.isfinite(value) and value > 0)):
                raise ValueError(f"rod.{key} must be a finite length > 0 m, got {value!r}")

    @property
    def side_area(self) -> float:
        """Sagittal area height x length (m^2): the area side forces are normalised by."""
        return self.height * self.length

    @property
    def cap_area(self) -> float:
        """End-cap area width x height (m^2)."""
        return self.width * self.height


# Standard gravity, m/s^2: the lithostatic pressure rho g z of the Froude number of RateLaw.
GRAVITY = 9.80665


@dataclasses.dataclass(frozen=True)
class RateLaw:
    """How the normal forces grow with speed: a factor ``1 + a Fr + b Fr^2`` on them.

    ``Fr = v_n / sqrt(g z)`` compares the surface's normal speed (lateral ``|w|`` for the sides,
    axial ``|u|`` for a cap) with the lithostatic pressure at its mean depth z (``rho v_n^2``
    against ``rho g z``), so the ``b`` term is the depth-independent inertial drag of order
    ``rho v_n^2`` per frontal area (the Poncelet form) and the ``a`` term a rate dependence that
    fades with depth. The factor multiplies the normal forces only: on the sides the part normal
    to the axis (eq. 20's F_perp), on a leading cap the part along the axis (normal to the
    face); the tangential (frictional) parts stay rate independent, as the DEM drags show (side
    F_par at psi = 0 does not rise with speed).

    Attributes:
      linear: a, dimensionless, >= 0. quadratic: b, dimensionless, >= 0. Both 0: the paper's
        rate-independent law.
    """

    linear: float
    quadratic: float

    def __post_init__(self):
        for key in ("linear", "quadratic"):
            value = getattr(self, key)
            if (isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)
                    or not (math.isfinite(value) and 0.0 <= value <= 100.0)):
                raise ValueError(f"rate.{key} must lie in [0, 100] (dimensionless), got "
                                 f"{value!r}")

    def factor(self, speed, depth) -> np.ndarray:
        """The factor at ``speed`` (m/s) and mean depth ``depth`` (m below the surface; 1
        where depth <= 0, where there is no force to scale)."""
        v = np.asarray(speed, dtype=float)
        z = np.asarray(depth, dtype=float)
        root = np.sqrt(GRAVITY * np.maximum(z, 0.0))
        fr = np.divide(v, root, out=np.zeros(np.broadcast(v, root).shape), where=root > 0)
        return 1.0 + self.linear * fr + self.quadratic * fr * fr

    def is_zero(self) -> bool:
        return self.linear == 0.0 and self.quadratic == 0.0


# Ref: sandfish/data/rate_drag_glass-3mm-lp.csv: the project's DEM (3 mm glass LP, 10,353
# grains, phi 0.610) dragging the table S3 rod at 0.05, 0.1, 0.2, 0.4, 0.8 m/s at 2.5 cm depth
# and at 0.05, 0.8 m/s at 1.5 and 3.5 cm, psi = 90 (side F_perp) and 0 (cap normal force).
# Fitted by sandfish.dem.rate_fit (one law for both surfaces and all depths, a quasi-static
# force per surface and depth). Both forms collapse the three depths on Fr:
# - DEM_RATE_LAW, the default: the inertial (Poncelet) term alone, b = 0.648 +- 0.062 (a = 0):
#   every drag within 14 %; flat at rest, as the paper's law (speed independent below about
#   40 cm/s, section 5); the animal's gait at 2 Hz keeps its eta within 0.3 % (tapered, uniform,
#   robot; tests/test_rate_law.py).
# - DEM_RATE_LAW_TWO_TERM: a = 0.887 +- 0.087, b = 0.204 +- 0.047: 16 of 18 drags within 3 %
#   (the largest miss 16 %, cap at 1.5 cm, 0.8 m/s). Its linear term makes the forces rise
#   already at the animal's speeds (+11 % from Fr 0.1 to 0.2) and moves the uniform sandfish's
#   eta by +2.1 % at 2 Hz: our DEM, not the paper's experiments (refs. 22, 47, 48), shows it.
# Used for every medium: the Froude scaling carries the bulk density; grains of other sizes
# are not measured.
DEM_RATE_LAW = RateLaw(linear=0.0, quadratic=0.648)
DEM_RATE_LAW_TWO_TERM = RateLaw(linear=0.887, quadratic=0.204)
RATE_INDEPENDENT = RateLaw(linear=0.0, quadratic=0.0)


@dataclasses.dataclass(frozen=True)
class Grains:
    """Particle and contact parameters of a simulated granular medium (table S1, "Simulation").

    Attributes:
      name: preset name.
      diameters: particle diameters (m) of the mixture.
      number_fractions: fraction of particles of each diameter (sums to 1).
      density: particle density, kg/m^3.
      hardness: k in F_n = k delta^(3/2) - G_n v_n delta^(1/2), kg s^-2 m^-1/2.
      damping: G_n, kg m^-1/2 s^-1.
      mu_pp: particle-particle Coulomb friction coefficient.
      mu_bp: body-particle Coulomb friction coefficient.
      restitution: particle-particle restitution coefficient at 0.48 m/s impact.
    """

    name: str
    diameters: tuple[float, ...]
    number_fractions: tuple[float, ...]
    density: float
    hardness: float
    damping: float
    mu_pp: float
    mu_bp: float
    restitution: float

    @property
    def mean_diameter(self) -> float:
        return float(np.dot(self.diameters, self.number_fractions))


@dataclasses.dataclass(frozen=True)
class RegionCoefficients:
    """Piecewise-linear stress coefficients of table S2 for one region, in Pa.

    P_perp = cs_perp + c_perp * psi, P_par = cs_par + c_par * psi (region 1 uses
    ``c_par * (pi/2 - psi)`` for the parallel stress; see supplement eq. 7).
    """

    c_perp: float
    cs_perp: float
    c_par: float
    cs_par: float


@dataclasses.dataclass(frozen=True)
class Medium:
    """A granular medium as the resistive force theory sees it.

    Construction validates it (ValueError naming the medium, the surface and what fails): every
    force resistive (:meth:`ForceFit.resistance_problem`, sides and cap), the side's normal force
    F_perp not zero everywhere (C_S > 0 and gamma > 0), constants finite, rod sizes and
    ``reference_depth`` finite and > 0, ``volume_fraction`` in (0, 1). A cap force that is zero
    everywhere is allowed (no end-cap drag).

    Attributes:
      name: preset or user name.
      side: eq. 20 fit of the forces on the rod's length (sides), N on ``rod``.
      cap: eq. 20 fit of the forces on one end cap, N on ``rod``.
      rod: the rod the fits were measured on.
      volume_fraction: packing fraction phi of the bed.
      reference_depth: depth (m) of the rod's centre below the free surface at which the fits hold.
      grains: particle and contact parameters (table S1), or None for a user medium.
      regions: table S2 coefficients by region number (1, 2, 3), where the paper gives them.
      rate: how the normal forces grow with speed (:class:`RateLaw`; default the DEM fit,
        :data:`DEM_RATE_LAW`; :data:`RATE_INDEPENDENT` is the paper's law).
    """

    name: str
    side: ForceFit
    cap: ForceFit
    rod: Rod
    volume_fraction: float
    reference_depth: float = REFERENCE_DEPTH_M
    grains: Grains | None = None
    regions: dict[int, RegionCoefficients] | None = None
    rate: RateLaw = DEM_RATE_LAW

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name.strip()):
            raise ValueError(f"medium name must be a non-empty string, got {self.name!r}")
        where = f"medium {self.name!r}"
        for key, cls in (("side", ForceFit), ("cap", ForceFit), ("rod", Rod)):
            if not isinstance(getattr(self, key), cls):
                raise ValueError(f"{where}: {key} must be a {cls.__name__}, got "
                                 f"{type(getattr(self, key)).__name__}")
        for key, lo, hi in (("volume_fraction", 0.0, 1.0), ("reference_depth", 0.0, math.inf)):
            value = getattr(self, key)
            bad_type = isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)
            if bad_type or not (math.isfinite(value) and lo < value < hi):
                unit = "" if key == "volume_fraction" else " m"
                allowed = "(0, 1)" if key == "volume_fraction" else "(0, inf)"
                raise ValueError(f"{where}: {key} must lie in {allowed}{unit}, got {value!r}")
        if self.grains is not None and not isinstance(self.grains, Grains):
            raise ValueError(f"{where}: grains must be a Grains or None, got "
                             f"{type(self.grains).__name__}")
        if not isinstance(self.rate, RateLaw):
            raise ValueError(f"{where}: rate must be a RateLaw, got {type(self.rate).__name__}")
        if self.regions is not None and not (
                isinstance(self.regions, dict)
                and all(isinstance(r, RegionCoefficients) for r in self.regions.values())):
            raise ValueError(f"{where}: regions must be a dict of RegionCoefficients or None")
        for surface in ("side", "cap"):
            problem = getattr(self, surface).resistance_problem(surface)
            if problem:
                raise ValueError(f"{where}: {problem}")
        if self.side.is_zero():
            raise ValueError(f"{where}: the side force is zero at every psi (C_S sin(beta_0) "
                             "and C_F cos psi + C_L (1 - sin psi) vanish): a body in it feels "
                             "no resistance, so there is nothing to swim in")
        # F_perp rises with psi (C_S, gamma >= 0): its largest value is at psi = pi/2
        if not float(self.side.perpendicular(math.pi / 2)) > 0:
            raise ValueError(f"{where}: the side force F_perp is zero at every psi (C_S = "
                             f"{self.side.c_s:g}, gamma = {self.side.gamma:g}): without lateral "
                             "resistance a wave cannot push the body forward (eq. 3.5's thrust "
                             "is P_perp) and the zero-net-force swimmer has no unique velocity")

    # --- forces on the reference rod, newtons ---------------------------------------------------
    def side_forces(self, psi) -> tuple[np.ndarray, np.ndarray]:
        """(F_perp, F_par) in N on the reference rod's sides at the reference depth."""
        p = _check_psi(psi)
        return self.side.perpendicular(p), self.side.parallel(p)

    def cap_forces(self, psi) -> tuple[np.ndarray, np.ndarray]:
        """(F_normal, F_shear) in N on one end cap, ``psi`` = angle of velocity to the rod axis.

        ``F_normal`` is normal to the cap face (along the rod axis): eq. 20's F_perp evaluated at
        pi/2 - psi. ``F_shear`` lies in the cap plane: eq. 20's F_par at pi/2 - psi.
        """
        p = math.pi / 2 - _check_psi(psi)
        return self.cap.perpendicular(p), self.cap.parallel(p)

    # --- stresses, pascals ---------------------------------------------------------------------
    def side_stresses(self, psi) -> tuple[np.ndarray, np.ndarray]:
        """(P_perp, P_par) in Pa: side forces over the rod's sagittal area b d."""
        fp, fa = self.side_forces(psi)
        return fp / self.rod.side_area, fa / self.rod.side_area

    def cap_stresses(self, psi) -> tuple[np.ndarray, np.ndarray]:
        """(P_normal, P_shear) in Pa: cap forces over the cap area b^2."""
        fn, fs = self.cap_forces(psi)
        return fn / self.rod.cap_area, fs / self.rod.cap_area

    # --- depth ---------------------------------------------------------------------------------
    def depth_factor(self, depth) -> np.ndarray:
        """Force multiplier at ``depth`` (m below the free surface): depth / reference, 0 above."""
        d = np.asarray(depth, dtype=float)
        return np.maximum(d, 0.0) / self.reference_depth

    def with_fits(self, side: ForceFit | None = None, cap: ForceFit | None = None,
                  name: str | None = None) -> Medium:
        """A copy with other fits (e.g. refitted from DEM rod drag)."""
        return dataclasses.replace(self, side=side or self.side, cap=cap or self.cap,
                                   name=name or self.name, regions=None)

    def with_rate(self, rate: RateLaw) -> Medium:
        """A copy with another rate law (:data:`RATE_INDEPENDENT`: the paper's law)."""
        return dataclasses.replace(self, rate=rate)


# --- presets --------------------------------------------------------------------------------------

# Ref: table S1 (simulation column), 3 mm glass particles.
GLASS_3MM = Grains(
    name="glass-3mm",
    diameters=(3.0 * _MM, 3.4 * _MM),
    number_fractions=(0.5, 0.5),
    density=2.47 * _G_PER_CM3,
    hardness=2e6,
    damping=15.0,
    mu_pp=0.10,
    mu_bp=0.27,
    restitution=0.88,
)
# Ref: table S1 (simulation column), 6 mm plastic particles.
PLASTIC_6MM = Grains(
    name="plastic-6mm",
    diameters=(5.81 * _MM, 5.93 * _MM),
    number_fractions=(0.5, 0.5),
    density=1.06 * _G_PER_CM3,
    hardness=2e5,
    damping=5.0,
    mu_pp=0.080,
    mu_bp=0.27,
    restitution=0.88,
)
GRAINS: dict[str, Grains] = {g.name: g for g in (GLASS_3MM, PLASTIC_6MM)}

# Ref: section 3 and figure S3: square rod 1.6 x 1.6 x 4 cm in 3 mm glass.
ROD_3MM = Rod(width=1.6 * _CM, height=1.6 * _CM, length=4.0 * _CM)
# Ref: figure S4: square rod 1.6 x 1.6 x 7 cm in 6 mm plastic.
ROD_6MM = Rod(width=1.6 * _CM, height=1.6 * _CM, length=7.0 * _CM)

# Ref: table S2 (N/cm^2), fitted to the 3 mm LP force laws of figure 2b,c.
_TABLE_S2_N_PER_CM2 = {
    1: dict(c_perp=0.0, cs_perp=0.79, c_par=0.27, cs_par=0.0),
    2: dict(c_perp=0.36, cs_perp=0.3, c_par=0.0, cs_par=0.16),
    3: dict(c_perp=1.3, cs_perp=0.0, c_par=0.14, cs_par=0.074),
}
TABLE_S2 = {
    region: RegionCoefficients(**{k: v * _N_PER_CM2 for k, v in coeffs.items()})
    for region, coeffs in _TABLE_S2_N_PER_CM2.items()
}

MEDIA: dict[str, Medium] = {
    "glass-3mm-lp": Medium(
        name="glass-3mm-lp",
        side=ForceFit(5.57, 2.30, -1.74, 1.93),  # Ref: table S3, 3 mm LP length
        cap=ForceFit(19.52, 1.24, -0.99, 0.14),  # Ref: table S3, 3 mm LP end cap
        rod=ROD_3MM,
        volume_fraction=0.60,  # Ref: section 2, loosely packed
        grains=GLASS_3MM,
        regions=TABLE_S2,
    ),
    "glass-3mm-cp": Medium(
        name="glass-3mm-cp",
        side=ForceFit(7.70, 2.79, -2.03, 1.575),  # Ref: table S3, 3 mm CP length
        cap=ForceFit(42.16, 1.87, -1.58, 0.088),  # Ref: table S3, 3 mm CP end cap
        rod=ROD_3MM,
        volume_fraction=0.62,  # Ref: section 2, closely packed
        grains=GLASS_3MM,
    ),
    "plastic-6mm": Medium(
        name="plastic-6mm",
        side=ForceFit(3.21, 1.34, -0.82, 2.79),  # Ref: table S3, 6 mm length
        cap=ForceFit(0.73, 0.30, -0.19, 0.52),  # Ref: table S3, 6 mm end cap
        rod=ROD_6MM,
        # Figure S4 says "loosely packed" without a number; we assume the 3 mm LP value.
        volume_fraction=0.60,
        grains=PLASTIC_6MM,
    ),
}


def medium_names() -> tuple[str, ...]:
    return tuple(MEDIA)


def get_medium(medium: str | Medium) -> Medium:
    """Return a preset by name (or the Medium itself). Raises ValueError for an unknown name."""
    if isinstance(medium, Medium):
        return medium
    try:
        return MEDIA[medium]
    except (KeyError, TypeError):
        raise ValueError(
            f"medium must be one of {', '.join(MEDIA)} (or a Medium), got {medium!r}") from None


# --- fitting eq. 20 to measured rod-drag tables -------------------------------------------------

@dataclasses.dataclass(frozen=True)
class FitReport:
    """Result of fitting eq. 20: the fit, its RMS residual (N) and R^2 over both components."""

    fit: ForceFit
    rms_residual: float
    r_squared: float


def fit_force_law(psi: Sequence[float], f_perp: Sequence[float], f_par: Sequence[float],
                  surface: str = "side", initial: ForceFit | None = None,
                  resistive: bool = False) -> FitReport:
    """Least-squares fit of eq. 20 to measured (psi, F_perp, F_par) points.

    Args:
      psi: angles between velocity and rod axis, rad in [0, pi/2].
      f_perp, f_par: measured forces (N) normal to and along the surface's reference direction:
        for ``surface="side"`` the rod axis, for ``surface="cap"`` the cap face (so ``f_perp`` is
        the force along the rod axis on the cap).
      surface: "side" or "cap"; for caps the law is evaluated at pi/2 - psi.
      initial: starting constants (default: 3 mm LP preset of the same surface).
      resistive: constrain the fit to resistive constants (C_F >= 0 and C_F + C_L >= 0, beside
        C_S >= 0 and gamma > 0: :meth:`ForceFit.resistance_problem`), for noisy data whose
        free optimum would push back somewhere (a DEM swimmer's segments).
    """
    if surface not in ("side", "cap"):
        raise ValueError(f"surface must be 'side' or 'cap', got {surface!r}")
    p = _check_psi(psi)
    fp = np.asarray(f_perp, dtype=float)
    fa = np.asarray(f_par, dtype=float)
    if not (p.shape == fp.shape == fa.shape) or p.ndim != 1:
        raise ValueError(
            f"psi, f_perp, f_par must be 1-D of one length, got {p.shape}, {fp.shape}, {fa.shape}")
    if p.size < 4:
        raise ValueError(f"need at least 4 points to fit 4 constants, got {p.size}")
    if not (np.all(np.isfinite(fp)) and np.all(np.isfinite(fa))):
        raise ValueError("f_perp and f_par must be finite")
    arg = math.pi / 2 - p if surface == "cap" else p
    if initial is None:
        preset = MEDIA["glass-3mm-lp"]
        initial = preset.cap if surface == "cap" else preset.side

    # resistive: fit (C_S, C_F, C_F + C_L, gamma) with all four bounded below
    def constants(x):
        return (x[0], x[1], x[2] - x[1], x[3]) if resistive else tuple(x)

    def residual(x):
        f = ForceFit(*constants(x))
        return np.concatenate([f.perpendicular(arg) - fp, f.parallel(arg) - fa])

    x0 = np.array(initial.as_tuple())
    lower = [0.0, -np.inf, -np.inf, 1e-6]
    if resistive:
        x0 = np.array([x0[0], max(x0[1], 0.0), max(x0[1] + x0[2], 0.0), x0[3]])
        lower = [0.0, 0.0, 0.0, 1e-6]
    sol = optimize.least_squares(residual, x0=x0, bounds=(lower, [np.inf] * 4),
                                 x_scale="jac")
    sol.x = np.array(constants(sol.x))
    res = sol.fun
    data = np.concatenate([fp, fa])
    ss_tot = float(np.sum((data - data.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res**2)) / ss_tot if ss_tot > 0 else float("nan")
    return FitReport(ForceFit(*map(float, sol.x)), float(np.sqrt(np.mean(res**2))), r2)


def _table_columns(label: str, table) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (psi, F_perp, F_par) columns of a rod-drag table; ValueError naming ``label``."""
    if isinstance(table, dict):
        raise ValueError(f"{label} must be a (psi, F_perp, F_par) triple of columns, got a dict "
                         f"with keys {sorted(map(str, table))}")
    try:
        columns = [np.asarray(c, dtype=float) for c in table]
    except (TypeError, ValueError) as err:
        raise ValueError(f"{label} must be a (psi, F_perp, F_par) triple of 1-D sequences of "
                         f"numbers: {err}") from None
    shapes = [c.shape for c in columns]
    if len(columns) != 3 or any(len(sh) != 1 for sh in shapes) or len(set(shapes)) != 1:
        hint = ""
        if len(columns) > 3 and all(sh == (3,) for sh in shapes):
            hint = " (this looks like rows of (psi, F_perp, F_par): pass the columns, e.g. rows.T)"
        raise ValueError(f"{label} must be a (psi, F_perp, F_par) triple of 1-D sequences of one "
                         f"length, got {len(columns)} items of shapes {shapes}{hint}")
    return columns[0], columns[1], columns[2]


def medium_from_table(name: str, side_table, cap_table, rod: Rod, volume_fraction: float,
                      reference_depth: float = REFERENCE_DEPTH_M,
                      grains: Grains | None = None) -> tuple[Medium, FitReport, FitReport]:
    """Fit eq. 20 to measured rod-drag tables and build the (validated) Medium.

    Table format: each of ``side_table`` and ``cap_table`` is a triple of columns
    ``(psi, F_perp, F_par)``, three 1-D sequences of one length (at least 4 points), not a list
    of rows:

    - ``psi``: angle between the rod's velocity and its axis, rad in [0, pi/2];
    - ``side_table``: ``F_perp`` the force on the rod's sides normal to the axis, ``F_par`` the
      force along the axis (both N, positive against the motion);
    - ``cap_table``: ``F_perp`` the force on the leading end cap normal to the cap face (along
      the rod axis), ``F_par`` the force in the cap plane (N, positive against the motion);

    measured on ``rod`` with its centre ``reference_depth`` (m) below the free surface, as
    :func:`sandfish.dem.fit.fit_table` reads them from a rod-drag CSV. A fit whose force would
    push along the motion somewhere is refused (:class:`Medium`).

    Returns the medium and the two fit reports (side, cap).
    """
    side = fit_force_law(*_table_columns("side_table", side_table), surface="side")
    cap = fit_force_law(*_table_columns("cap_table", cap_table), surface="cap")
    medium = Medium(name=name, side=side.fit, cap=cap.fit, rod=rod,
                    volume_fraction=volume_fraction, reference_depth=reference_depth,
                    grains=grains)
    return medium, side, cap


# Keys of a medium as a dict (the JSON of sandfish.dem.fit.save_medium), SI units.
_MEDIUM_KEYS = ("name", "side", "cap", "rod", "volume_fraction", "reference_depth", "grains")
_OPTIONAL_KEYS = ("grains", "metadata", "rate")


def medium_from_dict(data, source: str = "medium") -> Medium:
    """The Medium described by ``data``: the dict :func:`sandfish.dem.fit.save_medium` writes.

    Keys: ``name`` (str); ``side`` and ``cap``: ``{"c_s", "c_f", "c_l", "gamma"}`` (N, N, N,
    dimensionless; eq. 20 on ``rod``); ``rod``: ``{"width", "height", "length"}`` (m);
    ``volume_fraction`` in (0, 1); ``reference_depth`` (m, > 0); optional ``rate``
    (``{"linear", "quadratic"}``, :class:`RateLaw`; default :data:`DEM_RATE_LAW`), ``grains``
    (a name of :data:`GRAINS`, or null) and ``metadata`` (anything, not read). Values must be
    JSON numbers.
    Raises ValueError naming ``source`` (e.g. the file) and the key for an unknown or missing
    key, a wrong type, or a medium that :class:`Medium` refuses.
    """

    def table(obj, where: str, keys: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict:
        if not isinstance(obj, dict):
            raise ValueError(f"{source}: {where.rstrip('.') or 'the medium'} must be an object "
                             f"with keys {', '.join(keys)}, got {type(obj).__name__}")
        allowed = keys + tuple(k for k in optional if k not in keys)
        unknown = [k for k in obj if k not in allowed]
        if unknown:
            raise ValueError(f"{source}: unknown key {where + str(unknown[0])!r} (allowed at "
                             f"this level: {', '.join(allowed)})")
        missing = [k for k in keys if k not in obj and k not in optional]
        if missing:
            raise ValueError(f"{source}: missing key {where + missing[0]!r}")
        return obj

    def number(obj: dict, key: str, where: str) -> float:
        value = obj[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{source}: {where}{key} must be a number, got {value!r}")
        return float(value)

    top = table(data, "", _MEDIUM_KEYS, _OPTIONAL_KEYS)
    fits = {}
    for surface in ("side", "cap"):
        t = table(top[surface], f"{surface}.", _FIT_KEYS)
        fits[surface] = {k: number(t, k, f"{surface}.") for k in _FIT_KEYS}
    rod = table(top["rod"], "rod.", ("width", "height", "length"))
    rate = DEM_RATE_LAW
    if "rate" in top:
        t = table(top["rate"], "rate.", ("linear", "quadratic"))
        rate = {k: number(t, k, "rate.") for k in ("linear", "quadratic")}
    grains = top.get("grains")
    if grains is not None and not (isinstance(grains, str) and grains in GRAINS):
        raise ValueError(f"{source}: grains must be one of {', '.join(GRAINS)} or null, "
                         f"got {grains!r}")
    try:
        return Medium(name=top["name"], side=ForceFit(**fits["side"]), cap=ForceFit(**fits["cap"]),
                      rod=Rod(**{k: number(rod, k, "rod.") for k in ("width", "height", "length")}),
                      volume_fraction=number(top, "volume_fraction", ""),
                      reference_depth=number(top, "reference_depth", ""),
                      grains=None if grains is None else GRAINS[grains],
                      rate=rate if isinstance(rate, RateLaw) else RateLaw(**rate))
    except ValueError as err:
        if str(err).startswith(f"{source}:"):
            raise
        raise ValueError(f"{source}: {err}") from None
