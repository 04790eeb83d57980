"""sandfish.kinematics: eq. 4.1 and 4.2 gaits, their derivatives, midlines and sinusoid fits."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sandfish import kinematics as K
from sandfish import models
from sandfish.targets import target

SANDFISH_LENGTHS = np.full(50, 0.12 / 50)


def _cycle(frequency, phases=64, offset=0.0):
    return (np.arange(phases) + offset) / (phases * frequency)


def test_gaits_are_vectorised_over_time():
    t = np.zeros((3, 4))
    assert K.sandfish_joint_angles(t, 0.2, 2.0).shape == (3, 4, 49)
    assert K.robot_joint_angles(t, 0.9, 1.0, 0.5, 7).shape == (3, 4, 6)
    assert K.sandfish_joint_angles(0.1, 0.2, 2.0, 5).shape == (4,)


@pytest.mark.parametrize("which", ["sandfish", "robot"])
def test_analytic_velocities_match_finite_differences(which):
    rng = np.random.default_rng(7)
    t = rng.uniform(0.0, 2.0, size=16)
    h = 1e-6
    if which == "sandfish":
        def q(tt):
            return K.sandfish_joint_angles(tt, 0.3, 2.5, 50, xi=1.3)

        v = K.sandfish_joint_velocities(t, 0.3, 2.5, 50, xi=1.3)
    else:
        def q(tt):
            return K.robot_joint_angles(tt, 0.7, 1.2, 0.8, 9)

        v = K.robot_joint_velocities(t, 0.7, 1.2, 0.8, 9)
    fd = (q(t + h) - q(t - h)) / (2 * h)
    # Central differences at h = 1e-6 s are accurate to ~1e-8 rad/s here (truncation h^2 q'''
    # and rounding 1e-16 / h).
    assert np.allclose(v, fd, atol=1e-7)


@pytest.mark.parametrize("which", ["sandfish", "robot"])
def test_waves_travel_from_head_to_tail(which):
    t = np.linspace(0.0, 1.0, 4001)[:-1]
    if which == "sandfish":
        q = K.sandfish_joint_angles(t, 0.2, 1.0, 20)
    else:
        q = K.robot_joint_angles(t, 0.9, 1.0, 1.0, 7)
    peak_phase = np.unwrap(2 * np.pi * t[np.argmax(q, axis=0)])
    assert np.all(np.diff(peak_phase) > 0)  # each joint peaks after the one ahead of it


def test_midline_geometry():
    pts = K.midline([0.0, 0.0], [1.0, 2.0, 3.0])
    assert np.allclose(pts, [[0, 0], [-1, 0], [-3, 0], [-6, 0]])
    pts = K.midline([math.pi / 2], [1.0, 2.0], points_per_segment=2)
    assert np.allclose(pts, [[0, 0], [-0.5, 0], [-1, 0], [-1, -1], [-1, -2]])
    batch = K.midline(np.zeros((5, 3)), np.ones(4))
    assert batch.shape == (5, 5, 2)


def test_midline_matches_mujoco_joint_anchors():
    # The kinematics' sign and frame conventions are those of the compiled model.
    model = models.build_model("robot")
    data = mujoco.MjData(model)
    q = K.robot_joint_angles(0.13, 0.9, 1.0, 1.0, 7)
    for j, angle in enumerate(q):
        data.qpos[model.jnt_qposadr[model.joint(f"joint_{j}").id]] = angle
    mujoco.mj_forward(model, data)
    points = [data.site("snout").xpos]
    points += [data.joint(f"joint_{j}").xanchor for j in range(6)]
    points += [data.site("tail_tip").xpos]
    mj = np.array(points)[:, :2] - data.site("snout").xpos[:2]
    assert np.allclose(K.midline(q, np.full(7, 0.04)), mj, atol=1e-12)


def test_fit_sinusoid_recovers_a_rotated_sinusoid():
    x = np.linspace(0.0, 0.084, 300)
    y = 0.018 * np.sin(2 * np.pi * x / 0.084 + 0.4) + 0.002
    rot = np.array([[math.cos(0.5), -math.sin(0.5)], [math.sin(0.5), math.cos(0.5)]])
    fit = K.fit_sinusoid(np.stack([x, y], axis=1) @ rot.T)
    assert fit.amplitude == pytest.approx(0.018, rel=1e-6)
    assert fit.wavelength == pytest.approx(0.084, rel=1e-6)
    assert fit.xi == pytest.approx(1.0, rel=1e-6)
    assert fit.residual < 1e-9
    straight = K.fit_sinusoid(np.stack([x, 0.0 * x], axis=1))
    assert straight.amplitude == 0.0 and straight.a_over_lambda == 0.0


def test_eq_4_1_body_fitted_over_a_cycle():
    # The 50-segment body at the animal's A/lambda = 0.22 (section 3), xi = 1. Measured: fitted
    # xi 0.995 to 1.011, A/lambda cycle mean 0.2051 (range 0.2035 to 0.2061), i.e. 6.8 % below
    # the command: eq. 4.1 advances the phase with arc length, so the body is a sinusoid in
    # tangent angle along the arc, which projects to a shorter wavelength than a sinusoid in x.
    q = K.sandfish_joint_angles(_cycle(2.0), 0.22, 2.0, 50)
    fit = K.fit_cycle(q, SANDFISH_LENGTHS)
    assert np.all(np.abs(fit.xi - 1.0) < 0.02)
    ratio = fit.a_over_lambda / 0.22
    assert 0.92 < ratio.mean() < 0.95
    assert np.ptp(ratio) < 0.02
    assert np.all(fit.relative_residual < 0.03)
    # The same offset is the continuum's: a dense (2000-segment) eq. 4.1 body fits the same
    # A/lambda to within 0.5 %, so it is not a discretisation error of the 50 segments.
    dense = K.sandfish_joint_angles(_cycle(2.0, 8), 0.22, 2.0, 2000)
    lines = K.midline(dense, np.full(2000, 0.12 / 2000))
    fine = np.mean([K.fit_sinusoid(line[::10]).a_over_lambda for line in lines])
    assert fit.a_over_lambda.mean() == pytest.approx(fine, rel=5e-3)


def test_robot_inverse_gives_the_target_shape_in_mujoco():
    # beta_0 from the eq. 4.2 inverse, then the shape read back from the compiled robot at 32
    # phases that the inverse never sampled (offset half a step from its 64): cycle mean within
    # 5 % of the target, the paper's own A/lambda resolution for the robot (+- 0.01 on its
    # optimum 0.24, section 6 / figure 7b, taken at the robot's 0.2). Measured: beta_0 = 0.8995
    # rad, mean 0.2000, cycle range 0.1961 to 0.2022 (at most 1.9 % off; the paper reports up to
    # 30 % for its robot, section 4.2).
    target_a = target("robot.a_over_lambda").value
    tolerance = target("robot.a_opt").error / target_a
    beta_0 = K.robot_beta0_for(target_a, 1.0, 7)
    model = models.build_model("robot")
    data = mujoco.MjData(model)
    adr = [model.jnt_qposadr[model.joint(f"joint_{j}").id] for j in range(6)]
    ratios = []
    for t in _cycle(0.5, 32, offset=0.25):
        data.qpos[adr] = K.robot_joint_angles(t, beta_0, 1.0, 0.5, 7)
        mujoco.mj_forward(model, data)
        ends = [data.site("snout").xpos] + [data.joint(f"joint_{j}").xanchor for j in range(6)]
        ends = np.array(ends + [data.site("tail_tip").xpos])[:, :2]
        dense = np.concatenate([a + (b - a) * np.linspace(0, 1, 20, endpoint=False)[:, None]
                                for a, b in zip(ends[:-1], ends[1:], strict=True)] + [ends[-1:]])
        ratios.append(K.fit_sinusoid(dense).a_over_lambda / target_a)
    ratios = np.array(ratios)
    assert tolerance == pytest.approx(0.05)
    assert abs(ratios.mean() - 1.0) < tolerance
    assert np.max(np.abs(ratios - 1.0)) < tolerance
    report = K.robot_form_deviation(target_a, 1.0, 7, beta_0=beta_0)
    assert report["max_relative_deviation"] == pytest.approx(np.max(np.abs(ratios - 1)), abs=0.01)
    assert 0.01 < report["shape_residual"] < 0.1  # a 7-piece polyline is not a sinusoid


def test_robot_inverse_tends_to_the_continuum():
    # For many segments, beta_0 N tends to a constant (the joint angle is curvature x segment
    # length). Measured beta_0 N: 6.297 (N = 7), 6.323 (N = 48).
    b7 = K.robot_beta0_for(0.2, 1.0, 7) * 7
    b48 = K.robot_beta0_for(0.2, 1.0, 48) * 48
    assert b48 == pytest.approx(b7, rel=0.01)


def test_results_are_bit_for_bit_repeatable():
    q = K.sandfish_joint_angles(_cycle(1.0, 8), 0.2, 1.0, 50)
    a = K.fit_cycle(q, SANDFISH_LENGTHS).a_over_lambda
    assert np.array_equal(a, K.fit_cycle(q, SANDFISH_LENGTHS).a_over_lambda)


@pytest.mark.parametrize("call, message", [
    (lambda: K.sandfish_joint_angles(0.0, 0.2, 2.0, n_segments=1), r"n_segments must be an "
                                                                   r"integer >= 2, got 1"),
    (lambda: K.sandfish_joint_angles(0.0, -0.1, 2.0), r"a_over_lambda must lie in \[0, 10\]"),
    (lambda: K.sandfish_joint_angles(0.0, 0.2, -1.0), r"frequency must lie in \[0, 1000\]"),
    (lambda: K.sandfish_joint_angles(np.nan, 0.2, 1.0), r"t must be finite"),
    (lambda: K.robot_joint_angles(0.0, 0.5, 0.0, 1.0), r"xi must lie in \(0, 20\], got 0.0"),
    (lambda: K.robot_joint_angles(0.0, 4.0, 1.0, 1.0), r"beta_0 must lie in \[0, 3.14159"),
    (lambda: K.robot_beta0_for(0.7), r"a_over_lambda must lie in \(0, 0.6\], got 0.7"),
    (lambda: K.robot_beta0_for(0.2, n_segments=2), r"n_segments must be >= 3"),
    (lambda: K.midline([0.1], [0.1, -0.1]), r"segment_lengths must be N >= 2 finite values"),
    (lambda: K.midline([0.1, 0.2], [0.1, 0.1]), r"joint_angles must have shape \(\.\.\., 1\)"),
    (lambda: K.fit_sinusoid(np.zeros((3, 2))), r"points must have shape \(M >= 5, 2\)"),
    (lambda: K.fit_sinusoid(np.zeros((6, 2))), r"end points coincide"),
])
def test_bad_arguments_raise_value_error_naming_them(call, message):
    with pytest.raises(ValueError, match=message):
        call()
