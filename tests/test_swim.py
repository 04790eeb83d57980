"""The swimming simulation (sandfish.swim) against the paper and the inertia-free swimmer."""

import json
import subprocess
import sys

import numpy as np
import pytest

from sandfish import models, rft, swim
from sandfish.stepper import DEFAULT_DT
from sandfish.targets import target

A_ANIMAL = 0.22  # Ref: section 3 / 4.1, the animal's A/lambda used for the simulations


@pytest.fixture(scope="module")
def tapered_lp():
    return swim.simulate("sandfish", "glass-3mm-lp", A_ANIMAL, 2.0, shape="tapered", cycles=1)


@pytest.fixture(scope="module")
def uniform_lp():
    return swim.simulate("sandfish", "glass-3mm-lp", A_ANIMAL, 2.0, shape="uniform", cycles=1)


def test_default_timestep_is_at_least_1e_4(tapered_lp):
    assert DEFAULT_DT >= 1e-4
    assert tapered_lp.parameters["dt"] == DEFAULT_DT


@pytest.mark.parametrize("medium", ["glass-3mm-lp", "glass-3mm-cp", "plastic-6mm"])
def test_sandfish_swims_forward_head_first_in_every_medium(medium):
    res = swim.simulate("sandfish", medium, A_ANIMAL, 2.0, cycles=1, transient_cycles=0.5)
    assert res.v_x > 0 and res.eta > 0.3
    # head first: the snout leads the centre of mass along the direction of travel
    assert (res.snout[-1, 0] - res.com[-1, 0]) > 0


def test_tapered_eta_in_paper_range_and_uniform_slower(tapered_lp, uniform_lp):
    # The paper's sandfish values span 0.45 (flat-head simulation, section 4.1) to 0.75
    # (reduced-head-drag RFT, section 4.1); widened by 0.05, the measured excess of our
    # reduced-head-drag RFT over that 0.75 (0.794, REPRODUCTION.md). Measured 0.689 (tapered)
    # and 0.482 (uniform).
    low = target("sim.eta_flat_head").value - 0.05
    high = target("rft.eta_reduced_head").value + 0.05
    assert low <= tapered_lp.eta <= high
    assert uniform_lp.eta < tapered_lp.eta
    assert uniform_lp.v_x < tapered_lp.v_x
    # the body realises the commanded wave: fitted xi ~ 1, A/lambda within a few % of 0.22 (a
    # sinusoid in tangent angle is not one in x; sandfish.kinematics measures 0.206 for eq. 4.1)
    assert tapered_lp.xi_fitted == pytest.approx(1.0, abs=0.03)
    assert tapered_lp.a_over_lambda_fitted == pytest.approx(0.206, abs=0.01)


def test_forward_speed_linear_in_frequency():
    # Ref: figure 1d: v_x linear in f, i.e. eta independent of f. Granular forces are speed
    # independent, so only inertia (small here) can bend the line.
    freqs = np.array([0.5, 1.0, 2.0, 4.0])
    v = np.array([swim.simulate(frequency=f, cycles=1, transient_cycles=0.5).v_x
                  for f in freqs])
    slope, intercept = np.polyfit(freqs, v, 1)
    r2 = 1 - np.sum((v - (slope * freqs + intercept)) ** 2) / np.sum((v - v.mean()) ** 2)
    assert r2 > 0.99
    assert abs(intercept) < 0.05 * v.max()


@pytest.mark.parametrize("shape", ["tapered", "uniform"])
def test_mujoco_agrees_with_inertia_free_sandfish(shape, tapered_lp, uniform_lp):
    # Inertia is ~1e-3 of the granular forces for the 16 g sandfish, so the dynamic and the
    # quasi-static swimmer must agree; 1 %: below the paper's smallest relative error on eta
    # (0.57 +- 0.01, 1.8 %, section 4.1). Measured: 0.16 % (tapered) and
    # 0.15 % (uniform) with kp = 100 N m/rad servos (1.5 % for the uniform body at kp = 10).
    mj = tapered_lp if shape == "tapered" else uniform_lp
    free = swim.simulate_inertia_free("sandfish", "glass-3mm-lp", A_ANIMAL, 2.0, shape=shape,
                                      cycles=1)
    assert mj.eta == pytest.approx(free.eta, rel=0.01)
    assert mj.yaw_amplitude_deg == pytest.approx(free.yaw_amplitude_deg, rel=0.15)


def test_mujoco_agrees_with_inertia_free_robot():
    # At the robot experiments' 0.5 Hz (section 4.2) inertial forces of the 0.63 kg robot are
    # < 1 % of the granular ones: measured difference 0.07 %. (At 2 Hz it is 1.9 %: inertia.)
    mj = swim.simulate("robot", "plastic-6mm", 0.2, 0.5, cycles=1, transient_cycles=0.5)
    free = swim.simulate_inertia_free("robot", "plastic-6mm", 0.2, 0.5, cycles=1)
    assert mj.eta == pytest.approx(free.eta, rel=0.01)


def test_locking_recoil_raises_eta_toward_rft():
    free = swim.simulate_inertia_free(shape="uniform", cycles=1)
    locked = swim.simulate_inertia_free(shape="uniform", cycles=1, recoil=False)
    pure = rft.wave_efficiency(A_ANIMAL, head_drag=1.0)
    assert locked.yaw_amplitude_deg < 1e-9 and locked.lateral_amplitude < 1e-12
    assert free.eta < locked.eta
    assert abs(locked.eta - pure) < abs(free.eta - pure)


def test_robot_eta_rises_with_segments_and_plateaus():
    # Ref: figure 5b: eta(N) rises and plateaus near N = 15 (f = 2 Hz, A/lambda = 0.2).
    eta = {n: swim.simulate("robot", "plastic-6mm", 0.2, 2.0, n_segments=n, cycles=1,
                            transient_cycles=0.5).eta for n in (7, 15, 30)}
    assert eta[7] < eta[15]
    assert eta[15] == pytest.approx(eta[30], rel=0.10)


def test_eta_converged_in_dt_and_regularisation(tapered_lp):
    half_dt = swim.simulate(dt=DEFAULT_DT / 2, cycles=1)
    half_eps = swim.simulate(v_eps=tapered_lp.parameters["v_eps"] / 2, cycles=1)
    assert half_dt.eta == pytest.approx(tapered_lp.eta, rel=0.01)
    assert half_eps.eta == pytest.approx(tapered_lp.eta, rel=0.01)


def test_same_seed_same_numbers_bit_for_bit(tapered_lp):
    again = swim.simulate("sandfish", "glass-3mm-lp", A_ANIMAL, 2.0, shape="tapered", cycles=1)
    np.testing.assert_array_equal(again.com, tapered_lp.com)
    np.testing.assert_array_equal(again.joint_angles, tapered_lp.joint_angles)
    assert again.eta == tapered_lp.eta


@pytest.mark.parametrize("kwargs, name", [
    (dict(body="snake"), "body"),
    (dict(a_over_lambda=0.0), "a_over_lambda"),
    (dict(frequency=-1.0), "frequency"),
    (dict(dt=0.01), "dt"),
    (dict(cycles=0.0), "cycles"),
    (dict(shape="round"), "shape"),
    (dict(body="robot", shape="tapered"), "shape"),
    (dict(medium="mud"), "medium"),
    (dict(depth=-0.01), "depth"),
    (dict(frequency=1e-6), r"3e\+10 physics steps .* at most 1e\+07"),  # 152 GiB of rows before
    (dict(cycles=900, transient_cycles=100, samples_per_cycle=1000), "samples"),
    (dict(v_eps=1e-9), "v_eps"),
    (dict(stepper="gpu"), "stepper"),
    (dict(xi=0.05), "xi"),
    (dict(frequency=True), "frequency must be a number in .* got True"),  # numpy reads it as 1
    # plain mj_step treats the force explicitly: eta 18 % off at 2e-4 s (plugins/granular/README)
    (dict(stepper="mj_step", dt=2e-4), r"dt must lie in \[1e-07, 0.0001\] s with stepper mj_step"),
])
def test_bad_input_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        swim.simulate(**kwargs)


def test_metrics_are_json_ready(tapered_lp):
    text = json.dumps(tapered_lp.as_dict())
    obj = json.loads(text)
    for key in ("eta", "speed_per_cycle", "v_x", "lambda", "a_over_lambda_fitted",
                "yaw_amplitude_deg"):
        assert np.isfinite(obj[key])


def test_cli_swim_json_and_plot(tmp_path):
    png = tmp_path / "swim.png"
    out = subprocess.run([sys.executable, "-m", "sandfish.cli", "swim", "--body", "robot",
                          "--medium", "plastic-6mm", "--a-over-lambda", "0.2", "--frequency",
                          "2", "--cycles", "1", "--transient-cycles", "0.5", "--json",
                          "--plot", str(png)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    obj = json.loads(out.stdout)
    assert {"eta", "speed_per_cycle", "v_x", "lambda", "a_over_lambda_fitted",
            "yaw_amplitude_deg"} <= set(obj)
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_cli_swim_bad_input_exits_2():
    out = subprocess.run([sys.executable, "-m", "sandfish.cli", "swim", "--frequency", "-2"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


def test_gait_beyond_the_joint_range_runs_against_the_limits_or_is_refused_on_request():
    # Ref: section 6: beyond xi ~ 1.3 the robot's servos cannot reach A/lambda = 0.22. By
    # default the hinge limits hold the joints (measured: at most 1.5 mrad past the +-90 deg
    # range after the start, eta 0.3856) and the result says what was exceeded;
    # joint_limits="refuse" refuses the gait before any step.
    with pytest.raises(ValueError, match="joint range"):
        swim.simulate("robot", "plastic-6mm", 0.22, 0.5, xi=1.6, cycles=1,
                      joint_limits="refuse")
    res = swim.simulate("robot", "plastic-6mm", 0.22, 0.5, xi=1.6, cycles=1)
    assert res.parameters["limits_exceeded"] == [
        "joint range: needs 97.9 deg, the joints reach +-90 deg"]
    assert res.parameters["joint_limits"] == "constrain"
    reach = models.body_spec("robot").servo.ctrl_range
    assert np.max(np.abs(res.joint_angles)) - reach < 3e-3
    assert 0.3 < res.eta < 0.45
    with pytest.raises(ValueError, match="joint_limits"):
        swim.simulate("robot", joint_limits="clip")


def test_dive_with_head_stress_slows_the_tapered_sandfish(tapered_lp):
    # Ref: section 7: a sandfish constrained in a plane at 22 deg, head stress 1.5 x the body's,
    # swims ~16 % slower than level. Measured here: 12.6 % (tapered). The tolerance (5-25 %)
    # brackets the paper's single number: its simulation is DEM-coupled, ours is RFT-forced.
    dive = swim.simulate(shape="tapered", cycles=1, dive_angle_deg=22.0, head_stress_factor=1.5)
    reduction = 1.0 - dive.v_x / tapered_lp.v_x
    assert 0.05 < reduction < 0.25
    assert dive.parameters["dive_angle_deg"] == 22.0
    # head stress alone (level) also slows it, the tilt alone (deeper head) too
    assert swim.simulate(shape="tapered", cycles=1, head_stress_factor=1.5).v_x < tapered_lp.v_x
    with pytest.raises(ValueError, match="dive_angle_deg"):
        swim.simulate(dive_angle_deg=80.0)
    with pytest.raises(ValueError, match="head_stress_factor"):
        swim.simulate(head_stress_factor=-1.0)


def test_a_gait_beyond_the_rated_joint_speed_runs_and_is_recorded():
    # Figure 5b runs the robot at 2 Hz: 11.3 rad/s of joint speed for servos rated 7.48 rad/s
    # (Hitec HSR-5980SG at 7.4 V, sandfish.models.constants). The run goes on, as the paper's
    # did, and its result says what was exceeded; the CLI prints it as a note.
    res = swim.simulate("robot", frequency=2.0, cycles=0.5, transient_cycles=0.0)
    assert res.parameters["limits_exceeded"] == [
        "joint speed: needs 11.3 rad/s, the servos are rated 7.48 rad/s"]
    assert swim.simulate("robot", cycles=0.5, transient_cycles=0.0).parameters[
        "limits_exceeded"] == []
    out = subprocess.run([sys.executable, "-m", "sandfish.cli", "swim", "--body", "robot",
                          "--frequency", "2", "--cycles", "0.5", "--transient-cycles", "0",
                          "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "note: the gait exceeds the robot's joint speed" in out.stderr
    assert json.loads(out.stdout)["limits_exceeded"]
