"""The contact law at one contact: the two regularisations of Coulomb friction (contact_force).

A contact of fixed overlap along n = +z is sheared at a constant slip velocity along +x, step by
step, as the DEM integrator would; no particles, no time integration of the grains.
"""

import math

import numpy as np
import pytest

from sandfish.dem.contact import ContactLaw, contact_force
from sandfish.dem.presets import PRESETS

PRESET = PRESETS["glass-3mm"]
K = PRESET.grains.hardness
K_T = PRESET.tangential_stiffness_ratio * 1.5 * K
DELTA = 5e-6  # m, a typical bed overlap (0.3 % of the radius)
DT = PRESET.dt
MU = PRESET.grains.mu_bp
F_N = K * DELTA**1.5  # no normal damping below: v_n = 0
# The presets run the spring without tangential damping (DemPreset.spring_damping = 0); a
# nonzero value here exercises the damping's place in the Coulomb cap.
G_T = 15.0  # kg m^-1/2 s^-1


def _shear(history: bool, slip_speeds, s=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)):
    """Tangential force F_x at each step of the slip-velocity sequence ``slip_speeds`` (m/s)."""
    g_t = G_T if history else PRESET.tangential_damping
    law = ContactLaw(K, 0.0, g_t, K_T if history else 0.0, MU)
    sx, sy, sz = s
    out = []
    for v in slip_speeds:
        hit, fx, fy, fz, cx, cy, cz, sx, sy, sz = contact_force(
            *normal, DELTA, v, 0.0, 0.0, law, history, DT, sx, sy, sz)
        assert hit
        if normal == (0.0, 0.0, 1.0):
            assert fz == pytest.approx(F_N, rel=1e-12)
        out.append(fx)
    return np.array(out), (sx, sy, sz)


def test_spring_sticks_then_slides_at_mu_fn():
    v = 1e-3
    f, s = _shear(True, [v] * 400)
    sd = math.sqrt(DELTA)
    # sticking: spring on the accumulated slip plus its damping, both against the slip
    for n in (1, 10, 100):
        expect = -(K_T * sd * v * DT * n + G_T * sd * v)
        assert f[n - 1] == pytest.approx(expect, rel=1e-9)
    # sliding: exactly Coulomb, spring and damping together; the spring holds the rest
    assert f[-1] == pytest.approx(-MU * F_N, rel=1e-12)
    assert K_T * sd * s[0] == pytest.approx(MU * F_N - G_T * sd * v, rel=1e-12)
    # reversing the slip unloads the spring elastically first (hysteresis): one step back
    # changes the force by the spring increment and the damping's reversal, not a jump to
    # +mu F_n
    back, _ = _shear(True, [-v], s=s)
    assert back[0] == pytest.approx(-MU * F_N + K_T * sd * v * DT + 2 * G_T * sd * v,
                                    rel=1e-9)


def test_static_friction_does_not_depend_on_slip_speed():
    # The same 0.1 mm of slip at 0.1 mm/s and at 10 mm/s: the spring reaches mu F_n either way;
    # the viscous regularisation carries only a fraction of it when the slip is slow.
    travel = 1e-4
    for history in (True, False):
        f_slow, _ = _shear(history, [1e-4] * int(round(travel / (1e-4 * DT))))
        f_fast, _ = _shear(history, [1e-2] * int(round(travel / (1e-2 * DT))))
        ratio = f_slow[-1] / f_fast[-1]
        if history:
            assert ratio == pytest.approx(1.0, rel=1e-9)
        else:
            assert ratio < 0.02, ratio  # 0.1 mm/s is far below the ~1 cm/s viscous scale


def test_displacement_stays_in_the_tangent_plane():
    # a stored displacement along +x, with the contact normal tilted: it is projected onto the
    # new tangent plane (no normal component), as it must for a rolling contact
    tilt = math.radians(20.0)
    normal = (math.sin(tilt), 0.0, math.cos(tilt))
    _, s = _shear(True, [0.0], s=(1e-7, 0.0, 0.0), normal=normal)
    assert abs(np.dot(s, normal)) < 1e-20
