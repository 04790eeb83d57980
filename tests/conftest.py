"""Shared fixtures: the project's bodies (sandfish.models) on their gaits (sandfish.kinematics).

A :class:`Body` bundles a compiled model of ``sandfish.models.build_model`` with what the
granular-force and stepper tests need: its spec, the bed surface height for the spec's burial
depth (the body's mid-plane sits at z = 0), and the gait the paper drives it with.
"""

from __future__ import annotations

import dataclasses
import functools
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless (as the Makefile): dm_control imports GL

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from sandfish import kinematics, models  # noqa: E402
from sandfish.media import get_medium  # noqa: E402

A_OVER_LAMBDA = {"sandfish": 0.22, "robot": 0.2}  # Ref: section 3 (animal), section 4.2 (robot)
FREQUENCY = {"sandfish": 2.0, "robot": 0.5}  # Hz. Ref: figure 7 caption


@functools.cache
def _robot_beta0(a_over_lambda: float, n_segments: int) -> float:
    return kinematics.robot_beta0_for(a_over_lambda, 1.0, n_segments)


@dataclasses.dataclass(frozen=True)
class Body:
    """A compiled body, its spec and gait. Lengths in m, angles in rad, times in s."""

    spec: models.BodySpec
    model: mujoco.MjModel
    xml: str

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def z_surface(self) -> float:
        """Bed surface height (m) putting the mid-plane (z = 0) at the spec's burial depth."""
        return float(self.spec.burial_depth)

    def gait(self, t, a_over_lambda: float | None = None, frequency: float | None = None):
        """Joint targets at time t: eq. 4.1 (sandfish) or eq. 4.2 (robot), one period."""
        a = A_OVER_LAMBDA[self.name] if a_over_lambda is None else a_over_lambda
        f = FREQUENCY[self.name] if frequency is None else frequency
        n = self.spec.n_segments
        if self.name == "sandfish":
            return kinematics.sandfish_joint_angles(t, a, f, n)
        return kinematics.robot_joint_angles(t, _robot_beta0(a, n), 1.0, f, n)

    def joint_qpos(self, data) -> np.ndarray:
        """The hinge angles joint_0 .. joint_{N-2} from ``data.qpos``."""
        return data.qpos[self._joint_adr]

    @functools.cached_property
    def _joint_adr(self) -> np.ndarray:
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, f"joint_{i}")
               for i in range(self.spec.n_segments - 1)]
        return self.model.jnt_qposadr[ids]


def make_body(body: str = "sandfish", n_segments: int | None = None, shape: str | None = None,
              root: str = "planar") -> Body:
    spec = models.body_spec(body, n_segments=n_segments, shape=shape, root=root)
    xml = models.model_xml(body, n_segments=n_segments, shape=shape, root=root)
    return Body(spec, mujoco.MjModel.from_xml_string(xml), xml)


def start_on_gait(body: Body, data: mujoco.MjData, **gait) -> None:
    """Joints on the gait's t = 0 shape, at rest, ctrl = targets, mean body axis along +x."""
    beta = body.gait(0.0, **gait)
    data.qpos[body._joint_adr] = beta
    points = kinematics.midline(beta, body.spec.segment_lengths)
    chord = points[0] - points[-1]  # tail tip to snout in the head frame
    yaw = -np.arctan2(chord[1], chord[0])
    m = body.model
    if body.spec.root == "planar":
        data.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root_yaw")]] = yaw
    else:
        data.qpos[3:7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    data.ctrl[:] = beta
    mujoco.mj_forward(m, data)


@pytest.fixture(scope="session")
def lp():
    return get_medium("glass-3mm-lp")


@pytest.fixture(scope="session")
def sandfish_body():
    return make_body("sandfish", 50, "uniform")


@pytest.fixture(scope="session")
def tapered_body():
    return make_body("sandfish", 50, "tapered")


@pytest.fixture(scope="session")
def robot_body():
    return make_body("robot")
