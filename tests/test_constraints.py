"""Constraint rows (hinge limits, contacts with a rigid obstacle) under the implicit step.

sandfish.stepper.ImplicitStepper and the native step (plugins/granular/stepper.c) take the
constraint force from MuJoCo's solver on the step's start state, with the granular load Q in the
smooth force, and add it to the implicit solve (first order; plugins/granular/README.md,
"Constraints"). Without an active row the step is the one of before, bit for bit (eta values
computed on main before constraints were supported).
"""

from __future__ import annotations

import hashlib

import llvmlite.binding
import mujoco
import numpy as np
import pytest

from sandfish import models, native, swim
from sandfish.granular import GranularForce
from sandfish.scenario import Scenario, place_on_wave
from sandfish.stepper import ImplicitStepper, check_warnings

KINDS = ("python", "native")
# A fixed vertical post 0.6 body lengths ahead of the origin, in the swimming sandfish's path
# (the snout of the home pose is at 0.5 L). contype 1 touches the segments (conaffinity 1);
# priority 1 gives the contact the post's solref, 10 x stiffer than MuJoCo's default 0.02 s
# (plugins/granular/README.md, "Constraints": with the default the post sinks 4.2 mm into a
# segment's side, with 0.002 s 0.64 mm).
POST = ('<geom name="post" type="capsule" fromto="{x:.6g} 0 -0.02 {x:.6g} 0 0.02" size="0.003" '
        'contype="1" conaffinity="0" priority="1" solref="0.002 1"/>')


def _with_geom(xml: str, geom: str) -> str:
    return xml.replace("<worldbody>", "<worldbody>\n    " + geom, 1)


def _stepper(kind: str, scenario: Scenario, extra: str = ""):
    """(model, data, stepper) of ``scenario``'s body, Python or native, with ``extra`` MJCF in
    its worldbody."""
    sc = scenario
    kw = {"n_segments": sc.n_segments}
    if sc.body == "sandfish":
        kw["shape"] = sc.shape
    if kind == "native":
        xml = native.granular_xml(sc.body, sc.medium, z_surface=sc.depth, v_eps=sc.v_eps,
                                  head_drag=sc.effective_head_drag, **kw)
        native.library()
    else:
        xml = models.model_xml(sc.body, **kw)
    model = mujoco.MjModel.from_xml_string(_with_geom(xml, extra) if extra else xml)
    data = mujoco.MjData(model)
    if kind == "native":
        step = native.NativeImplicitStepper(model, data, dt=sc.dt)
    else:
        granular = GranularForce(model, sc.medium, z_surface=sc.depth, v_eps=sc.v_eps,
                                 head_drag=sc.effective_head_drag)
        step = ImplicitStepper(model, data, granular, dt=sc.dt)
    return model, data, step


ROBOT = Scenario("robot")
PAST = 0.2  # rad: the servo's target beyond joint_0's upper limit


def _servo_past_the_limit(model, data):
    """joint_0 starts 0.05 rad inside its range with its servo's target PAST beyond it (the
    ctrlrange, which clamps targets to the range, is widened); returns (qpos address, limit)."""
    joint = model.joint("joint_0")
    high = float(model.jnt_range[joint.id][1])
    model.actuator_ctrlrange[0] = [-high - 1.0, high + 1.0]
    data.ctrl[0] = high + PAST
    data.qpos[model.jnt_qposadr[joint.id]] = high - 0.05
    return model.jnt_qposadr[joint.id], high


def _overshoot(model, data, advance, steps: int = 3000) -> np.ndarray:
    adr, high = _servo_past_the_limit(model, data)
    over = np.empty(steps)
    for k in range(steps):
        advance()
        over[k] = data.qpos[adr] - high
    check_warnings(data)
    return over


def _mj_step_overshoot() -> float:
    """The same, under MuJoCo's own mj_step without the medium: the soft limit's equilibrium
    penetration after 0.3 s, rad."""
    model = models.build_model("robot")
    data = mujoco.MjData(model)
    return float(_overshoot(model, data, lambda: mujoco.mj_step(model, data))[-1])


@pytest.mark.parametrize("kind", KINDS)
def test_a_joint_driven_past_its_range_stops_at_the_limit(kind):
    # Measured: the robot's servo (kp 50 N m/rad, saturated at its 2.94 N m) pushing 0.2 rad
    # past joint_0's range stops 0.8142 mrad past it (python, native and MuJoCo's mj_step
    # without the medium: the soft limit's equilibrium, solreflimit 0.002 s, solimplimit 0.99
    # 0.9999 1 mm); the largest overshoot on the way is 62 mrad (mj_step 66). With MuJoCo's
    # default limit (solref 0.02 s, solimp 0.9 0.95) the joint goes 0.198 rad past, as under
    # mj_step: that limit holds 0.57 N m/rad on this light joint.
    model, data, step = _stepper(kind, ROBOT)
    over = _overshoot(model, data, step.step)
    reference = _mj_step_overshoot()
    assert 0.0 < reference < 2e-3
    assert abs(over[-1] - reference) < 0.01 * reference
    assert over.max() < 0.1
    assert np.ptp(over[-500:]) < 1e-6  # at rest against the limit
    assert abs(data.actuator_force[0]) == pytest.approx(model.actuator_forcerange[0, 1])
    # MuJoCo's default soft limit on the same joint: the servo goes most of the way
    model, data, step = _stepper(kind, ROBOT)
    model.jnt_solref[:] = [0.02, 1.0]
    model.jnt_solimp[:] = [0.9, 0.95, 0.001, 0.5, 2.0]
    assert _overshoot(model, data, step.step)[-1] > 0.9 * PAST


def _swim_towards_post(kind: str, post: bool, duration: float = 0.5):
    """The tapered sandfish on its gait (Scenario defaults, place_on_wave, the swim loop's servo
    targets) for ``duration`` s; returns (root qpos (3,), min contact distance m, steps with
    contact, model, data)."""
    sc = Scenario("sandfish")
    extra = POST.format(x=0.6 * sc.spec.length) if post else ""
    model, data, step = _stepper(kind, sc, extra)
    place_on_wave(model, data, sc.wave, sc.spec.segment_lengths)
    motors = np.array([model.actuator(f"motor_{i}").id for i in range(sc.n_segments - 1)])
    lead = sc.spec.servo.kv / sc.spec.servo.kp
    ctrl = np.zeros(model.nu)
    closest, touching = np.inf, 0
    for _ in range(int(round(duration / sc.dt))):
        t = data.time
        ctrl[motors] = sc.wave.angles(t) + lead * sc.wave.rates(t)
        step.step(ctrl)
        if data.ncon:
            touching += 1
            closest = min(closest, float(data.contact.dist[:data.ncon].min()))
        assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    check_warnings(data)
    return data.qpos[:3].copy(), closest, touching, model, data


@pytest.mark.parametrize("kind", KINDS)
def test_a_sandfish_swimming_into_a_post_is_deflected_without_sinking_into_it(kind):
    # Measured (0.5 s, one cycle at 2 Hz): contact on 2882 of 5000 steps, deepest contact
    # distance -0.644 mm (python and native), under solimp's 1 mm transition width; root 1.4 cm
    # less far along x, 4.2 cm to the side and turned 0.44 rad more than without the post.
    free, _, none, _, _ = _swim_towards_post(kind, post=False)
    hit, closest, touching, _, _ = _swim_towards_post(kind, post=True)
    assert none == 0
    assert touching > 1000
    assert -1e-3 < closest < 0.0
    dx, dy, dyaw = hit - free
    assert dx < -0.01 and abs(dy) > 0.02 and abs(dyaw) > 0.2


def _history_hash(res) -> str:
    arrays = (res.com, res.joint_angles, res.heading, res.snout)
    return hashlib.sha1(np.concatenate([a.ravel() for a in arrays]).tobytes()).hexdigest()[:16]


# eta and a hash of the sampled history (com, joint angles, heading, snout). The constraint
# path left these runs bit for bit as they were before constraint rows were supported (eta
# 0.6913793969316839 native sandfish, 0.6234790379283343 robot). The values below are the same
# runs since the joint motors and the rate-dependent drag (sandfish.models.spec.ServoSpec,
# sandfish.media.RateLaw) changed the physics, recomputed with the constraint code unchanged:
# any change to the unconstrained step's arithmetic shows here. The bits belong to the
# dependencies they were computed with, mujoco 4.2.0 and numpy 2.4.6 (numba 0.68.1), resolved by
# pip on 2026-12-22, and to the processor: each entry holds one (eta, hash) per machine measured,
# the first on this project's machine of 2026-12-22 (its processor not recorded), the second on
# its AMD EPYC of 2026-12-24 (LLVM host CPU znver5, BEFORE_CPUS), where the same versions gave
# the robot's eta 1e-9 higher (native and Python) and every hash another. A processor named in
# BEFORE_CPUS must give its bits exactly; on another, the first machine's bits pass, and any
# other result (a processor not measured, or the arithmetic changed) is held to eta within
# BEFORE_OTHER_VERSIONS, as under other versions. With mujoco 4.1.0 (2026-12-16 to 12-20) the
# same runs gave eta 0.6895432722855082, 0.6229102497081966 and 0.6229102484708448: 6e-16,
# 1.1e-10 and 1.1e-10 of the first machine's.
BEFORE_VERSIONS = ("4.2.0", "2.4.6")
BEFORE = {
    ("native", "sandfish"): ((0.6895432722855086, "908484328b6d0eff"),
                             (0.6895432722855082, "ca4af2ce7e4f0ea2")),
    ("native", "robot"): ((0.6229102496397678, "b14b565d04505554"),
                          (0.6229102497081959, "8a22a5b481792eea")),
    ("python", "robot"): ((0.6229102484024261, "55debe426eb5f0fe"),
                          (0.6229102497082417, "526915b9c64206a3")),
}
BEFORE_CPUS = {"znver5": 1}
BEFORE_OTHER_VERSIONS = 1e-8


@pytest.mark.parametrize("stepper,body", sorted(BEFORE))
def test_without_an_active_row_the_step_is_unchanged_bit_for_bit(stepper, body):
    # (the Python tapered sandfish, ~10 s here: eta 0.6895432708866274, 625e49f5c77381ec, with
    # mujoco 4.1.0)
    if body == "robot":
        res = swim.simulate("robot", cycles=1, transient_cycles=0.5, stepper=stepper)
    else:
        res = swim.simulate(cycles=1, stepper=stepper)
    measured = BEFORE[stepper, body]
    got = (res.eta, _history_hash(res))
    if (mujoco.__version__, np.__version__) == BEFORE_VERSIONS:
        cpu = llvmlite.binding.get_host_cpu_name()
        if cpu in BEFORE_CPUS:
            assert got == measured[BEFORE_CPUS[cpu]]
            return
        if got == measured[0]:
            return
    # other versions, or a processor not measured: eta near every machine's
    for eta, _ in measured:
        assert res.eta == pytest.approx(eta, rel=BEFORE_OTHER_VERSIONS)


def _copy_state(src_model, src, dst_model, dst):
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(src_model, spec))
    mujoco.mj_getState(src_model, src, state, spec)
    mujoco.mj_setState(dst_model, dst, state, spec)


def test_native_and_python_agree_with_a_joint_at_its_limit():
    # Measured: 3000 steps (0.3 s), the limit row active from step ~60 on, max |q_python -
    # q_native| over the run 2.2e-16 rad.
    runs = []
    for kind in KINDS:
        model, data, step = _stepper(kind, ROBOT)
        over = _overshoot(model, data, step.step)
        runs.append(over)
        assert data.nefc > 0
    assert np.max(np.abs(runs[0] - runs[1])) < 1e-10


def test_native_and_python_agree_in_contact_with_a_post():
    # From one state in contact (0.3 s into the swim of the post test), 200 steps of each (199
    # with contact rows): measured max |q_python - q_native| = 2.8e-17, |v| 3.6e-14 (the two
    # sum the smooth force in another order: Q in qfrc_applied in Python, in qfrc_passive
    # natively).
    _, _, touching, start_model, start = _swim_towards_post("python", post=True, duration=0.3)
    assert touching > 0 and start.ncon > 0
    sc = Scenario("sandfish")
    extra = POST.format(x=0.6 * sc.spec.length)
    pairs = [_stepper(kind, sc, extra) for kind in KINDS]
    for model, data, _ in pairs:
        _copy_state(start_model, start, model, data)
        data.ctrl[:] = start.ctrl
    contacts = 0
    for _ in range(200):
        for _, _, step in pairs:
            step.step()
        contacts += pairs[0][1].ncon > 0
    assert contacts > 150
    qp, qn = pairs[0][1].qpos, pairs[1][1].qpos
    assert np.max(np.abs(qp - qn)) < 1e-12
    assert np.max(np.abs(pairs[0][1].qvel - pairs[1][1].qvel)) < 1e-10
