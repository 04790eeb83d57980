"""The 3D RFT force on any geoms (sandfish/granular/rft3d_force.py, rft3d_law.py,
rft3d_kernel.py): the regularised law against sandfish.granular.rft3d.facet_stress, its
Jacobian against finite differences, numba against numpy, and vertical support with the static
part (a box resting on the bed at the depth where zeta A d = m g)."""

import math

import mujoco
import numpy as np
import pytest

from sandfish.granular.rft3d import facet_stress
from sandfish.granular.rft3d_force import Rft3dForce
from sandfish.granular.rft3d_law import facet_law, lateral_coefficient
from sandfish.rft3d_support import settle
from sandfish.validation import Z_SURFACE_MAX

ZETA = 1.0e6  # N/m^3; every expected value below scales with it

MIXED = """
<mujoco>
  <asset><mesh name="tet" vertex="0 0 0  0.02 0 0  0 0.02 0  0 0 0.02"/></asset>
  <worldbody>
    <body name="crate" pos="0 0 0.005"><freejoint/>
      <geom type="box" size="0.02 0.01 0.005" group="2" mass="0.05"/></body>
    <body name="link_a" pos="0.1 0 0"><freejoint/>
      <geom type="capsule" size="0.004 0.01" euler="0 90 0" group="2"/>
      <body pos="0.025 0 0"><joint type="hinge" axis="0 0 1"/>
        <geom type="capsule" size="0.004 0.01" euler="0 90 0" group="2"/>
        <body pos="0.025 0 0"><joint type="hinge" axis="0 1 0"/>
          <geom type="sphere" size="0.006" group="2"/>
          <geom type="ellipsoid" size="0.004 0.006 0.003" pos="0.01 0 0" group="2"/></body>
      </body>
    </body>
    <body name="drum" pos="-0.1 0 0"><freejoint/>
      <geom type="cylinder" size="0.01 0.01" group="2"/>
      <geom type="mesh" mesh="tet" pos="0 0 -0.02" group="2"/>
      <geom type="sphere" size="0.01" pos="0 0 0.05" group="0"/></body>
  </worldbody>
</mujoco>"""


def random_state(model, data, rng, speed=0.2):
    """Free bodies straddling the surface z = 0 in random orientations, random velocities."""
    data.qpos[:] = model.qpos0
    data.qvel[:] = rng.normal(size=model.nv) * speed
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            adr = model.jnt_qposadr[j]
            data.qpos[adr + 2] += rng.uniform(-0.01, 0.005)
            quat = rng.normal(size=4)
            data.qpos[adr + 3:adr + 7] = quat / np.linalg.norm(quat)
        elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            data.qpos[model.jnt_qposadr[j]] = rng.uniform(-1, 1)
    mujoco.mj_forward(model, data)


@pytest.fixture(scope="module")
def mixed():
    model = mujoco.MjModel.from_xml_string(MIXED)
    return model, mujoco.MjData(model)


def random_facets(rng, count):
    normal = rng.normal(size=(count, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    normal[:count // 8] = [0.0, 0.0, -1.0]  # horizontal facets take the velocity's frame
    normal[count // 8:count // 4] = [0.0, 0.0, 1.0]
    return normal, rng.normal(size=(count, 3)) * 0.1, rng.uniform(-0.01, 0.05, count)


def test_regularised_law_is_facet_stress_far_from_the_regularisation():
    rng = np.random.default_rng(0)
    normal, velocity, depth = random_facets(rng, 400)
    area = rng.uniform(1e-5, 1e-4, 400)
    force, _ = facet_law(normal, velocity, depth, area, ZETA, 1e-12)
    unit = velocity / np.linalg.norm(velocity, axis=1, keepdims=True)
    expected = facet_stress(normal, unit, depth, ZETA) * area[:, None]
    assert np.abs(force - expected).max() <= 1e-12 * np.abs(expected).max()
    assert np.count_nonzero(np.any(force != 0, axis=1)) > 100  # leading, buried facets exist


def test_regularisation_scales_by_the_normal_speed():
    # a horizontal plate pushed down at x = v_eps feels 1/sqrt(2) of zeta A d
    force, _ = facet_law(np.array([[0.0, 0.0, -1.0]]), np.array([[0.0, 0.0, -2e-3]]),
                         np.array([0.03]), np.array([1e-4]), ZETA, 2e-3)
    assert force[0, 2] == pytest.approx(ZETA * 1e-4 * 0.03 / math.sqrt(2), rel=1e-12)
    assert lateral_coefficient() == pytest.approx(-0.124 + 0.253 + 0.007, abs=1e-15)


def test_law_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    normal, velocity, depth = random_facets(rng, 300)
    area = rng.uniform(1e-5, 1e-4, 300)
    _, dmat = facet_law(normal, velocity, depth, area, ZETA, 2e-3)
    step = 1e-7
    numeric = np.zeros_like(dmat)
    for j in range(3):
        dv = np.zeros(3)
        dv[j] = step
        plus, _ = facet_law(normal, velocity + dv, depth, area, ZETA, 2e-3, jacobian=False)
        minus, _ = facet_law(normal, velocity - dv, depth, area, ZETA, 2e-3, jacobian=False)
        numeric[:, :, j] = -(plus - minus) / (2 * step)
    scale = np.abs(dmat).max(axis=(1, 2))
    loaded = scale > 0
    # measured 2.4e-9: central differences of step 1e-7 m/s on forces ~1 N
    assert np.all(np.abs(dmat - numeric).max(axis=(1, 2))[loaded] <= 1e-7 * scale[loaded])


def test_every_geom_type_on_any_body_is_selected_by_group(mixed):
    model, _ = mixed
    force = Rft3dForce(model, ZETA, 0.0)
    names = {mujoco.mjtGeom(int(model.geom_type[g])).name for g in force.geom_ids}
    assert names == {"mjGEOM_BOX", "mjGEOM_CAPSULE", "mjGEOM_SPHERE", "mjGEOM_ELLIPSOID",
                     "mjGEOM_CYLINDER", "mjGEOM_MESH"}
    assert np.all(model.geom_group[force.geom_ids] == 2)  # the group-0 sphere is left alone
    assert force.n_facets == force.area.size == force.anchor.shape[0]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_numba_equals_numpy_and_stiffness_matches_finite_differences(mixed, seed):
    model, data = mixed
    rng = np.random.default_rng(seed)
    random_state(model, data, rng)
    out = {}
    for backend in ("numba", "numpy"):
        force = Rft3dForce(model, ZETA, 0.0, backend=backend)
        for _ in range(2):  # the second call sees anchors set by the first
            q, k = force.generalized(data)
        out[backend] = q.copy(), k.copy(), force.anchor.copy(), force
    q_nb, k_nb, anchor_nb, _ = out["numba"]
    q_np, k_np, anchor_np, reference = out["numpy"]
    assert np.abs(q_nb - q_np).max() <= 1e-12 * np.abs(q_np).max()
    assert np.abs(k_nb - k_np).max() <= 1e-12 * np.abs(k_np).max()
    assert np.array_equal(np.isnan(anchor_nb), np.isnan(anchor_np))  # none above the surface
    both = ~np.isnan(anchor_np)
    assert np.abs(anchor_nb[both] - anchor_np[both]).max() <= 1e-15  # m: the points' round-off
    # K = -dQ/dqvel by central differences (the anchors are position state: held)
    step, numeric = 1e-7, np.zeros_like(k_np)
    for j in range(model.nv):
        for sign in (1.0, -1.0):
            data.qvel[j] += sign * step
            mujoco.mj_forward(model, data)
            reference.anchor[:] = anchor_np
            numeric[:, j] -= sign * reference.generalized(data, stiffness=False)[0] / (2 * step)
            data.qvel[j] -= sign * step
    mujoco.mj_forward(model, data)
    # measured 5e-10 .. 2e-9 relative (differences of step 1e-7 across kinks of the law)
    assert np.abs(numeric - k_np).max() <= 1e-7 * np.abs(k_np).max()


def test_generalized_force_is_the_facet_forces_projected(mixed):
    model, data = mixed
    random_state(model, data, np.random.default_rng(5))
    force = Rft3dForce(model, ZETA, 0.0)
    q, _ = force.generalized(data, stiffness=False)
    state = force.facet_state(data)
    expected = np.zeros(model.nv)
    jacp = np.zeros((3, model.nv))
    for k in np.flatnonzero(state.loaded):
        mujoco.mj_jac(model, data, jacp, None, state.point[k], force.facet_body[k])
        expected += jacp.T @ state.force[k]
    assert np.abs(q - expected).max() <= 1e-12 * np.abs(expected).max()
    assert np.all(state.depth[state.loaded] > 0)


def test_apply_writes_wrenches_that_mujoco_projects_to_q(mixed):
    model, data = mixed
    random_state(model, data, np.random.default_rng(6))
    force = Rft3dForce(model, ZETA, 0.0)
    q = force.generalized(data, stiffness=False)[0].copy()
    force.reset()
    data.xfrc_applied[:] = 0.0
    force.apply(data)
    projected = np.zeros(model.nv)
    for b in range(1, model.nbody):
        mujoco.mj_applyFT(model, data, data.xfrc_applied[b, :3], data.xfrc_applied[b, 3:],
                          data.xipos[b], b, projected)
    assert np.abs(projected - q).max() <= 1e-10 * np.abs(q).max()


@pytest.mark.parametrize("kwargs, match", [
    ({"medium": 0.0}, "zeta"), ({"medium": float("nan")}, "zeta"),
    ({"z_surface": float("inf")}, "z_surface"), ({"v_eps": 1e-9}, "v_eps"),
    ({"stick": -1e-3}, "stick"), ({"stick": 0.5}, "stick"), ({"resolution": 1}, "resolution"),
    ({"resolution": 65}, "resolution"), ({"resolution": 4.0}, "resolution"),
    ({"group": 6}, "group"), ({"group": 4}, "no geom in geom group 4"),
    ({"backend": "cuda"}, "backend")])
def test_bad_parameters_are_refused_by_name(mixed, kwargs, match):
    model, _ = mixed
    args = {"medium": ZETA, "z_surface": 0.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        Rft3dForce(model, **args)


def test_a_plane_in_the_group_is_refused_naming_it():
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom name="floor" type="plane" size="1 1 0.1" group="2"/>'
        '</worldbody></mujoco>')
    with pytest.raises(ValueError, match="floor"):
        Rft3dForce(model, ZETA, 0.0)


# --- vertical support (sandfish/rft3d_support.py) ----------------------------------------
@pytest.mark.parametrize("stepping", ["implicit", "mj_step", "plugin"])
def test_box_lowered_onto_the_bed_rests_at_its_equilibrium_depth(stepping):
    res = settle(zeta=ZETA, case="lowered", stepping=stepping, duration=1.5)
    # measured 1.019 d_eq (implicit at 1e-4 s and mj_step at 1e-5 s alike): the crane's
    # 1 cm/s carries it past by its last step's momentum and the static part's deflection
    assert res.final_depth == pytest.approx(res.d_eq, rel=0.10)
    assert res.creep < 1e-4  # m/s: below 0.1 mm/s after it settles (measured 5e-9)
    assert res.jitter < 1e-6  # m: no chatter (measured ~1e-9)


@pytest.mark.parametrize("stepping", ["implicit", "mj_step", "plugin"])
def test_box_released_at_the_surface_sinks_to_twice_the_equilibrium_and_stays(stepping):
    # rate independent: nothing dissipates the fall but the bed's own work, zeta A d^2 / 2 =
    # m g d at d = 2 m g / (zeta A); the static part then holds it, 1 % above after the
    # elastic rebound of its 0.1 mm deflection
    res = settle(zeta=ZETA, case="dropped", stepping=stepping, duration=0.6)
    assert res.max_depth == pytest.approx(2 * res.d_eq, rel=0.02)  # measured 2.0009
    assert res.creep < 1e-5 and res.jitter < 1e-6  # measured 0 and 0


def test_without_the_static_part_the_box_keeps_sinking():
    # the regularised rate-independent law alone carries the weight only while creeping
    res = settle(zeta=ZETA, case="dropped", duration=0.6, stick=0.0)
    assert res.creep > 5e-4  # m/s, measured 1.1 mm/s


@pytest.mark.parametrize("kwargs, match", [({"case": "thrown"}, "case"),
                                           ({"stepping": "rk4"}, "stepping"),
                                           ({"mass": 0.0}, "mass"),
                                           ({"duration": 0.1, "window": 0.2}, "window")])
def test_settle_refuses_bad_input_by_name(kwargs, match):
    with pytest.raises(ValueError, match=match):
        settle(**kwargs)


# --- bad input, searched ------------------------------------------------------------------
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_ANY = st.one_of(st.none(), st.booleans(), st.text(max_size=3),
                 st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6))
_RANGES = {"medium": (0.0, math.inf, False), "stick": (0.0, 1e-2, True),
           "v_eps": (1e-6, 10.0, True), "z_surface": (-Z_SURFACE_MAX, Z_SURFACE_MAX, True)}


@settings(max_examples=150, deadline=None)
@given(name=st.sampled_from(["medium", "z_surface", "v_eps", "stick", "resolution", "group"]),
       value=_ANY)
def test_any_bad_parameter_is_a_value_error_naming_it(mixed, name, value):
    model, _ = mixed
    args = {"medium": ZETA, "z_surface": 0.0, name: value}
    try:
        force = Rft3dForce(model, **args)
    except ValueError as err:
        label = {"medium": "zeta"}.get(name, name)
        assert label in str(err) or "no geom in geom group" in str(err)
        return
    # accepted: a finite value in its range, and the force then evaluates to finite numbers
    if name in _RANGES:
        lo, hi, closed = _RANGES[name]
        assert isinstance(value, (int, float)) and not isinstance(value, bool)
        assert (lo <= value if closed else lo < value) and value <= hi
    data = mujoco.MjData(model)
    random_state(model, data, np.random.default_rng(0))
    q, k = force.generalized(data)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(k))
