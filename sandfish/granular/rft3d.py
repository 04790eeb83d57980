"""3D granular resistive force theory on surface facets (numpy reference; nothing calls it yet).

2D law (Li, Zhang & Goldman 2013, Science 339:1408, "A terradynamics of legged locomotion on
granular media", doi:10.1126/science.1229163): a small plate element at depth ``|z|`` below the
free surface, moving in the vertical plane that contains its normal, feels on its leading
surface the stress ``(sigma_x, sigma_z) = (alpha_x, alpha_z)(beta, gamma) |z|`` with
``alpha = zeta * alpha_generic`` and::

    alpha_z = sum_{m=-1..1, n=0..1} [A_mn cos(2 m beta + n gamma) + B_mn sin(2 m beta + n gamma)]
    alpha_x = sum_{m=-1..1, n=0..1} [C_mn cos(2 m beta + n gamma) + D_mn sin(2 m beta + n gamma)]

(``2 pi (m beta / pi + n gamma / (2 pi)) = 2 m beta + n gamma``). :data:`GENERIC` holds the
generic coefficients A00 0.206, A10 0.169, B11 0.212, B01 0.358, B-11 0.055, C11 -0.124,
C01 0.253, C-11 0.007, D10 0.088 (all others 0). They give ``alpha_z(0, pi/2) = A00 + A10 +
B11 + B01 + B-11 = 1``: ``zeta`` (N/m^3) is the medium's vertical stress per unit depth on a
horizontal plate pushed straight down (the normalisation this module assumes; checked to
round-off in tests/test_rft3d.py).

Convention (the one that makes the Fourier series consistent; see "Sources" for the checks):
in the vertical plane spanned by a horizontal unit vector ``e`` and ``z`` (up),

* ``beta`` is the plate's tilt: its outward normal is ``+-(sin beta, -cos beta)`` in
  ``(e, z)``; ``beta = 0`` a horizontal plate, ``beta = pi/2`` a vertical one facing ``e``, and
  ``beta > 0`` a plate that rises along ``+e``. The series has period ``pi`` in ``beta``, so the
  two faces of a plate share a ``beta``; which face leads is told by the velocity;
* ``gamma`` is the velocity's angle below ``e``: ``v ~ (cos gamma, -sin gamma)``;
  ``gamma = pi/2`` straight down, ``-pi/2`` straight up;
* the stress is ``zeta |z| (-alpha_x e + alpha_z z)``: ``alpha_z > 0`` lifts, ``alpha_x > 0``
  resists motion along ``+e`` (a vertical plate dragged along ``+e``, ``beta = pi/2``,
  ``gamma = 0``: ``alpha_x = 0.370``, ``alpha_z = 0.037``).

Mirroring ``e -> -e`` maps ``(beta, gamma) -> (-beta, pi - gamma)``; the generic series obeys
``alpha_z(-beta, pi - gamma) = alpha_z(beta, gamma)`` and ``alpha_x(-beta, pi - gamma) =
-alpha_x(beta, gamma)`` exactly (the coefficients that would break it, A_m1, B_m0, C_m0, D_m1,
are zero), so the stress does not depend on the choice of ``e``, and the series, fitted on
``beta, gamma in [-pi/2, pi/2]``, extends to every direction.

3D extension (Treers, Cao & Stuart 2021, IEEE RA-L 6(2):1887, "Granular resistive force theory
implementation for three-dimensional trajectories", doi:10.1109/LRA.2021.3057052): project the
facet's unit velocity ``v`` onto the vertical plane that contains its normal ``n`` and onto the
horizontal in-plate direction perpendicular to that plane, and superpose the 2D stresses of the
two motions, each weighted by a function of its share of the velocity::

    e2 = (n_x, n_y, 0) / |(n_x, n_y, 0)|       (for a horizontal facet: the horizontal velocity
                                                direction, or x when v is vertical too)
    e1 = e2 x z                                (horizontal, in the facet's plane: n . e1 = 0)
    s1 = v . e1,  v23 = v - s1 e1,  u = v23 . e2,  w = v23 . z
    beta = atan2(n . e2, -n_z),  gamma = atan2(-w, u)
    sigma = zeta d [ f23 (-alpha_x(beta, gamma) e2 + alpha_z(beta, gamma) z) - alpha_y f1 e1 ]

with ``d`` the depth of the facet below the surface. Out of the plane the facet slides along
itself; its resistance is Treers' simplest form, the 2D in-plane drag of a horizontal plate
dragged horizontally: ``alpha_y = alpha_x(0, 0)`` (0.136 generic). Treers et al. weight the two
parts by scaling factors fitted to their experiments; their constants could not be checked
against the paper's text here, so this module uses the linear weights ``f23 = |v23|`` and
``f1 = s1`` (signed: ``-alpha_y s1 e1`` opposes the sliding), which share the fitted factors'
end points (0 with no velocity share, 1 with all of it), leave the 2D law exact for in-plane
motion (``s1 = 0``) and make the stress continuous in ``v`` for a given facet. Stated limit of
the method (Treers' too, whatever the weights): for a nearly horizontal facet (``|n_h| -> 0``)
the frame follows the direction of the tiny tilt, and the ``alpha_z`` constant part
(``A00 + A10``) scales with ``|v23|``, so the lift of a slightly tilted facet moving obliquely
depends on the tilt's azimuth and differs from the exactly horizontal facet's (whose frame is
the horizontal velocity's). Measured (tests/test_rft3d.py) for a facet tilted by 1e-6 rad
moving 0.5 rad below the horizontal: lift ``0.675 zeta d`` with the tilt along the motion,
``0.479 zeta d`` across it. The horizontal stress does not depend on the azimuth with the
generic coefficients (``alpha_x(0, gamma) = alpha_x(0, 0) cos gamma`` there): both are
``-alpha_x(0, 0) zeta d`` times the horizontal part of ``v``.

Loaded facets (Li 2013's leading-surface rule): only where ``n . v > 0`` (leading), ``d > 0``
(below the free surface) and ``|v| > 0`` (RFT is rate independent: only the direction of ``v``
enters; at rest it is undefined and the stress is 0). Linear in ``d``. World frame, z up; SI
(Pa, N/m^3, m, m/s).

Not implemented: Agarwal, Goldman & Kamrin 2023 (PNAS, "Mechanistic framework for
reduced-order models in soft materials: Application to three-dimensional granular intrusion",
3D-RFT). Its abstract builds it on spatial symmetry constraints, which would remove the limit
above, but (as its public MATLAB implementation GitHub KKKobefeng/3D-RFT, RFT3D.m, shows) it
replaces Li's Fourier alphas by its own fitted functions (three 20-term cubics in ``sin gamma``,
``cos beta`` and a third direction cosine that carries the normal's azimuth ``psi``) and the
medium scale by ``xi_n(rho_c, mu_int)``, so it cannot take the generic coefficients this
project specifies; it is the candidate for a later change.

Sources read (through the search tool; the paper texts only as abstracts and introductions):
the Li 2013 arXiv version (https://ar5iv.labs.arxiv.org/html/1303.7065), Treers 2021
(https://edg.berkeley.edu/publication/3d-rft, https://xplorestaging.ieee.org/document/9345981),
Agarwal 2023 (https://pmc.ncbi.nlm.nih.gov/articles/PMC9942863, arXiv 2205.14920). The nine
generic coefficients are the ones of a public implementation that cites Li 2013's Table S2
(GitHub andrew-boyle2962/RFT-Calculation, AlphaGenericTools.py): same values and signs. The angle
and sign convention agrees with Treers' public code (GitHub embodied-dexterity-group/
granular_rft_3D, rft_3D_body.m: ``beta = atan2(n_z, n.e2) + pi/2``, ``gamma = -atan2(v_z,
v.e2)``, force ``-alpha_x e2 + alpha_z z``) and with the physics: ``alpha_z(0, -pi/2) = -0.25``
(pulling a plate up is resisted downward, 4 x weaker than pushing down) and
``alpha_z(pi/4, 0) = 0.363`` vs ``alpha_z(-pi/4, 0) = 0.049`` (a plate that rises along its
motion is lifted). No medium's zeta is given here: Li 2013's per-medium values could not be
read from the paper, so :class:`Rft3dMedium` takes ``zeta`` from its caller.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

from sandfish.granular.facets import Facets
from sandfish.validation import check_surface

__all__ = [
    "GENERIC",
    "RftCoefficients",
    "Rft3dMedium",
    "FacetLoads",
    "alpha",
    "attack_and_intrusion_angles",
    "facet_stress",
    "facet_forces",
    "rigid_point_velocity",
]

#: |n_h| below which a facet counts as horizontal (its tilt direction is undefined).
HORIZONTAL_TOL = 1e-12
#: Tolerance on |normal| - 1 for the normals passed in.
UNIT_TOL = 1e-6

_M = (-1, 0, 1)
_N = (0, 1)


def _table(terms: dict) -> tuple:
    """A 3 x 2 table [m + 1][n] from {(m, n): value}; absent terms are 0."""
    for m, n in terms:
        if m not in _M or n not in _N:
            raise ValueError(f"Fourier index (m, n) must have m in {_M}, n in {_N}, "
                             f"got {(m, n)!r}")
    return tuple(tuple(float(terms.get((m, n), 0.0)) for n in _N) for m in _M)


@dataclasses.dataclass(frozen=True)
class RftCoefficients:
    """Fourier coefficients of Li 2013's ``alpha_z`` (A cos, B sin) and ``alpha_x`` (C, D).

    Each field is a 3 x 2 table ``[m + 1][n]`` for ``m in (-1, 0, 1)``, ``n in (0, 1)``,
    dimensionless: :func:`alpha` sums the series as it is, and :func:`facet_stress` multiplies
    it by the medium's ``zeta`` (N/m^3). Build one from ``{(m, n): value}`` with
    :meth:`from_terms`.
    """

    A: tuple
    B: tuple
    C: tuple
    D: tuple

    def __post_init__(self):
        for name in ("A", "B", "C", "D"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (3, 2):
                raise ValueError(f"coefficients.{name} must be a 3 x 2 table [m + 1][n], "
                                 f"got shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"coefficients.{name} must be finite, got {arr.tolist()!r}")
            object.__setattr__(self, name, tuple(map(tuple, arr.tolist())))

    @classmethod
    def from_terms(cls, A=None, B=None, C=None, D=None) -> RftCoefficients:
        """From dicts ``{(m, n): value}`` (absent terms 0)."""
        return cls(A=_table(A or {}), B=_table(B or {}), C=_table(C or {}), D=_table(D or {}))

    def arrays(self):
        """The four tables as (3, 2) float arrays."""
        return tuple(np.array(getattr(self, k), dtype=float) for k in ("A", "B", "C", "D"))


#: Li, Zhang & Goldman 2013's generic coefficients (Table S2 of the supplement, as quoted in
#: the module docstring); alpha_z(0, pi/2) = 1.
GENERIC = RftCoefficients.from_terms(
    A={(0, 0): 0.206, (1, 0): 0.169},
    B={(1, 1): 0.212, (0, 1): 0.358, (-1, 1): 0.055},
    C={(1, 1): -0.124, (0, 1): 0.253, (-1, 1): 0.007},
    D={(1, 0): 0.088},
)


def _check_coefficients(coefficients) -> RftCoefficients:
    if not isinstance(coefficients, RftCoefficients):
        raise ValueError(f"coefficients must be an RftCoefficients, got "
                         f"{type(coefficients).__name__}")
    return coefficients


def _check_zeta(zeta) -> float:
    if (isinstance(zeta, bool) or not isinstance(zeta, numbers.Real)
            or not math.isfinite(zeta) or zeta <= 0.0):
        raise ValueError(f"zeta must be a finite number > 0 (N/m^3), got {zeta!r}")
    return float(zeta)


def alpha(beta, gamma, coefficients: RftCoefficients = GENERIC):
    """``(alpha_x, alpha_z)`` of Li 2013's Fourier series at ``beta``, ``gamma`` (rad).

    Arrays broadcast; dimensionless for :data:`GENERIC` (times zeta gives N/m^3).
    """
    a, b, c, d = _check_coefficients(coefficients).arrays()
    beta = np.asarray(beta, dtype=float)
    gamma = np.asarray(gamma, dtype=float)
    alpha_x = np.zeros(np.broadcast(beta, gamma).shape)
    alpha_z = np.zeros_like(alpha_x)
    for i, m in enumerate(_M):
        for j, n in enumerate(_N):
            phase = 2.0 * m * beta + n * gamma
            cos, sin = np.cos(phase), np.sin(phase)
            alpha_z = alpha_z + a[i, j] * cos + b[i, j] * sin
            alpha_x = alpha_x + c[i, j] * cos + d[i, j] * sin
    return alpha_x, alpha_z


def _as_rows(value, name, count=None):
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and arr.shape == (3,) and count is not None:
        arr = np.broadcast_to(arr, (count, 3))
    if arr.ndim != 2 or arr.shape[1] != 3 or (count is not None and arr.shape[0] != count):
        want = "(F, 3)" if count is None else f"({count}, 3) or (3,)"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _check_normals(normal):
    normal = _as_rows(normal, "normal")
    err = np.abs(np.linalg.norm(normal, axis=1) - 1.0)
    if normal.shape[0] and err.max() > UNIT_TOL:
        raise ValueError(f"normal must be unit vectors (| |n| - 1 | <= {UNIT_TOL}), got "
                         f"max deviation {err.max():.3g}")
    return normal


def _plane_frame(normal, v_hat):
    """Treers' frame: e2 (horizontal normal direction), e1 = e2 x z, per row."""
    n_h = np.column_stack([normal[:, 0], normal[:, 1], np.zeros(len(normal))])
    n_h_len = np.linalg.norm(n_h, axis=1)
    v_h = np.column_stack([v_hat[:, 0], v_hat[:, 1], np.zeros(len(v_hat))])
    v_h_len = np.linalg.norm(v_h, axis=1)
    e2 = np.tile(np.array([1.0, 0.0, 0.0]), (len(normal), 1))
    use_v = (n_h_len <= HORIZONTAL_TOL) & (v_h_len > HORIZONTAL_TOL)
    use_n = n_h_len > HORIZONTAL_TOL
    e2[use_v] = v_h[use_v] / v_h_len[use_v, None]
    e2[use_n] = n_h[use_n] / n_h_len[use_n, None]
    e1 = np.column_stack([e2[:, 1], -e2[:, 0], np.zeros(len(e2))])  # e2 x z
    return e1, e2


def _unit_velocity(velocity):
    speed = np.linalg.norm(velocity, axis=1)
    v_hat = np.zeros_like(velocity)
    moving = speed > 0.0
    v_hat[moving] = velocity[moving] / speed[moving, None]
    return v_hat, moving


def attack_and_intrusion_angles(normal, velocity):
    """``(beta, gamma)`` (rad) of each facet in its Treers plane (module docstring).

    ``normal`` (F, 3) unit, ``velocity`` (F, 3) or (3,), world frame. ``beta`` is reduced to
    (-pi/2, pi/2] (the series has period pi in beta); ``gamma`` in (-pi, pi]. Rows at rest
    give ``gamma = 0``.
    """
    normal = _check_normals(normal)
    velocity = _as_rows(velocity, "velocity", len(normal))
    v_hat, _ = _unit_velocity(velocity)
    e1, e2 = _plane_frame(normal, v_hat)
    beta = np.arctan2(np.einsum("ij,ij->i", normal, e2), -normal[:, 2])
    beta = 0.5 * math.pi - np.mod(0.5 * math.pi - beta, math.pi)
    s1 = np.einsum("ij,ij->i", v_hat, e1)
    v23 = v_hat - s1[:, None] * e1
    gamma = np.arctan2(-v23[:, 2], np.einsum("ij,ij->i", v23, e2))
    return beta, gamma


def facet_stress(normal, velocity, depth, zeta, coefficients: RftCoefficients = GENERIC):
    """Stress vector (F, 3) in Pa on each facet: the 3D RFT of the module docstring.

    ``normal`` (F, 3) outward unit normals, ``velocity`` (F, 3) or (3,) facet velocities (m/s),
    ``depth`` (F,) depth below the free surface (m, > 0 below), all world frame (z up);
    ``zeta`` (N/m^3) the medium's scale. Zero on trailing facets (``n . v <= 0``), above the
    surface (``depth <= 0``) and at rest; linear in depth.
    """
    zeta = _check_zeta(zeta)
    coefficients = _check_coefficients(coefficients)
    normal = _check_normals(normal)
    count = len(normal)
    velocity = _as_rows(velocity, "velocity", count)
    depth = np.asarray(depth, dtype=float)
    if depth.shape != (count,):
        raise ValueError(f"depth must have shape ({count},), got {depth.shape}")
    if not np.all(np.isfinite(depth)):
        raise ValueError("depth must be finite")
    v_hat, moving = _unit_velocity(velocity)
    loaded = moving & (depth > 0.0) & (np.einsum("ij,ij->i", normal, v_hat) > 0.0)
    stress = np.zeros((count, 3))
    if not np.any(loaded):
        return stress
    n, v = normal[loaded], v_hat[loaded]
    e1, e2 = _plane_frame(n, v)
    s1 = np.einsum("ij,ij->i", v, e1)
    v23 = v - s1[:, None] * e1
    u = np.einsum("ij,ij->i", v23, e2)
    w = v23[:, 2]
    beta = np.arctan2(np.einsum("ij,ij->i", n, e2), -n[:, 2])
    gamma = np.arctan2(-w, u)
    alpha_x, alpha_z = alpha(beta, gamma, coefficients)
    alpha_y = float(alpha(0.0, 0.0, coefficients)[0])
    f23 = np.hypot(u, w)
    in_plane = f23[:, None] * (-alpha_x[:, None] * e2)
    in_plane[:, 2] += f23 * alpha_z
    out_of_plane = -alpha_y * s1[:, None] * e1
    stress[loaded] = zeta * depth[loaded, None] * (in_plane + out_of_plane)
    return stress


def rigid_point_velocity(points, origin, linear, angular):
    """Velocities (F, 3) of ``points`` (F, 3) on a rigid body: ``linear + angular x (p - o)``.

    ``origin`` (3,) the point whose velocity is ``linear`` (3,) m/s; ``angular`` (3,) rad/s;
    world frame.
    """
    points = _as_rows(points, "points")
    origin = np.asarray(origin, dtype=float).reshape(3)
    linear = np.asarray(linear, dtype=float).reshape(3)
    angular = np.asarray(angular, dtype=float).reshape(3)
    return linear + np.cross(angular, points - origin)


@dataclasses.dataclass(frozen=True)
class FacetLoads:
    """World-frame facet state and load: ``point`` (F, 3) m, ``normal`` (F, 3), ``depth`` (F,)
    m below the surface, ``stress`` (F, 3) Pa, ``force`` (F, 3) N = stress x area."""

    point: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    stress: np.ndarray
    force: np.ndarray

    @property
    def total_force(self) -> np.ndarray:
        """Sum of the facet forces (3,) N."""
        return self.force.sum(axis=0)

    def total_torque(self, about) -> np.ndarray:
        """Sum of ``(point - about) x force`` (3,) N m about the world point ``about``."""
        about = np.asarray(about, dtype=float).reshape(3)
        return np.cross(self.point - about, self.force).sum(axis=0)


def facet_forces(facets: Facets, geom_pos, geom_mat, velocity, z_surface, zeta,
                 coefficients: RftCoefficients = GENERIC) -> FacetLoads:
    """World-frame RFT force on each facet of a geom at pose (``geom_pos``, ``geom_mat``).

    ``facets`` in the geom frame (:func:`sandfish.granular.facets.geom_facets`); ``geom_pos``
    (3,) m and ``geom_mat`` (3, 3) or (9,) row-major rotation geom -> world (MuJoCo's
    ``data.geom_xpos[i]``, ``data.geom_xmat[i]``); ``velocity`` (F, 3) or (3,) world velocity
    of the facet points (e.g. :func:`rigid_point_velocity` of :attr:`FacetLoads.point`, or
    the world points ``geom_pos + geom_mat @ centroid``); ``z_surface`` the free surface
    height (m); ``zeta`` N/m^3.
    """
    if not isinstance(facets, Facets):
        raise ValueError(f"facets must be a Facets, got {type(facets).__name__}")
    pos = np.asarray(geom_pos, dtype=float)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise ValueError(f"geom_pos must be a finite (3,) vector, got {pos!r}")
    mat = np.asarray(geom_mat, dtype=float)
    if mat.shape == (9,):
        mat = mat.reshape(3, 3)
    if mat.shape != (3, 3) or not np.all(np.isfinite(mat)):
        raise ValueError(f"geom_mat must be a finite (3, 3) or (9,) rotation, got shape "
                         f"{mat.shape}")
    if np.abs(mat @ mat.T - np.eye(3)).max() > UNIT_TOL:
        raise ValueError("geom_mat must be a rotation (orthonormal rows)")
    z_surface = check_surface(z_surface)
    point = pos + facets.centroid @ mat.T
    normal = facets.normal @ mat.T
    depth = z_surface - point[:, 2]
    stress = facet_stress(normal, velocity, depth, zeta, coefficients)
    return FacetLoads(point=point, normal=normal, depth=depth, stress=stress,
                      force=stress * facets.area[:, None])


@dataclasses.dataclass(frozen=True)
class Rft3dMedium:
    """A granular medium for :func:`facet_stress`: ``zeta`` (N/m^3; Li 2013's N/cm^3 x 1e6)
    and the Fourier ``coefficients`` (default :data:`GENERIC`)."""

    zeta: float
    coefficients: RftCoefficients = GENERIC
    name: str = ""

    def __post_init__(self):
        object.__setattr__(self, "zeta", _check_zeta(self.zeta))
        _check_coefficients(self.coefficients)
        if not isinstance(self.name, str):
            raise ValueError(f"name must be a str, got {type(self.name).__name__}")

    def stress(self, normal, velocity, depth):
        """:func:`facet_stress` in this medium."""
        return facet_stress(normal, velocity, depth, self.zeta, self.coefficients)

    def forces(self, facets: Facets, geom_pos, geom_mat, velocity, z_surface) -> FacetLoads:
        """:func:`facet_forces` in this medium."""
        return facet_forces(facets, geom_pos, geom_mat, velocity, z_surface, self.zeta,
                            self.coefficients)
