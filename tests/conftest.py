"""Shared fixtures: small MJCF chains that follow docs/architecture.md, and the eq. 4.1 gait.

The chains stand in for ``sandfish.models.build_model`` in the granular-force and stepper
tests: bodies ``segment_i`` (head first) each with one box geom ``segment_i`` of class
``granular``, hinges ``joint_i`` at the child's front end, position servos ``motor_i``, root
joints ``root_x``/``root_y``/``root_yaw`` (planar) or ``root`` (free), and the custom numeric
``sandfish_head_drag``.
"""

from __future__ import annotations

import dataclasses
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless (as the Makefile): dm_control imports GL

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from sandfish.media import get_medium  # noqa: E402

# Ref: table S1 (simulation column): 12 cm, 16 g, 1.6 cm maximum width; height = width (b).
SANDFISH_LENGTH, SANDFISH_MASS, SANDFISH_WIDTH = 0.12, 0.016, 0.016
# Ref: section 4.2: servos 4 x 3 x 3.7 cm (length x width x height assumed), 7 segments.
ROBOT_SEGMENT = (0.04, 0.03, 0.037)
ROBOT_SEGMENT_MASS = 0.1  # kg, assumed (a standard servo with brackets); only tests use it
# Ref: section 4.1: width linear from the snout tip to 1/6 bl and from 3/5 bl to the tail tip.
TAPER_HEAD_END, TAPER_TAIL_START = 1.0 / 6.0, 3.0 / 5.0


@dataclasses.dataclass(frozen=True)
class Chain:
    """A test chain: its compiled model, segment sizes and servo gains."""

    model: mujoco.MjModel
    xml: str
    lengths: np.ndarray
    widths: np.ndarray
    height: float
    kp: float
    kv: float


def _widths(shape: str, n: int, length: float, width: float) -> np.ndarray:
    centres = (np.arange(n) + 0.5) / n  # fraction of body length from the snout
    if shape == "uniform":
        return np.full(n, width)
    head = np.clip(centres / TAPER_HEAD_END, 0.0, 1.0)
    tail = np.clip((1.0 - centres) / (1.0 - TAPER_TAIL_START), 0.0, 1.0)
    return width * np.minimum(head, tail)


def chain_xml(body: str = "sandfish", n_segments: int = 50, shape: str = "uniform",
              root: str = "planar", kp: float | None = None, kv: float | None = None,
              head_drag: float | None = None) -> Chain:
    """Build a contract-following chain (see module docstring). Lengths in m, masses in kg."""
    if body == "sandfish":
        lengths = np.full(n_segments, SANDFISH_LENGTH / n_segments)
        widths = _widths(shape, n_segments, SANDFISH_LENGTH, SANDFISH_WIDTH)
        height = SANDFISH_WIDTH
        volume = lengths * widths * height
        masses = SANDFISH_MASS * volume / volume.sum()
        kp = 20.0 if kp is None else kp
        kv = 1e-3 if kv is None else kv
    elif body == "robot":
        n_segments = 7
        lengths = np.full(7, ROBOT_SEGMENT[0])
        widths = np.full(7, ROBOT_SEGMENT[1])
        height = ROBOT_SEGMENT[2]
        masses = np.full(7, ROBOT_SEGMENT_MASS)
        kp = 20.0 if kp is None else kp
        kv = 0.05 if kv is None else kv
    else:
        raise ValueError(f"body must be 'sandfish' or 'robot', got {body!r}")
    if head_drag is None:
        head_drag = 0.3 if shape == "tapered" else 1.0
    if root == "planar":
        root_xml = ('<joint name="root_x" type="slide" axis="1 0 0"/>'
                    '<joint name="root_y" type="slide" axis="0 1 0"/>'
                    '<joint name="root_yaw" type="hinge" axis="0 0 1"/>')
    elif root == "free":
        root_xml = '<freejoint name="root"/>'
    else:
        raise ValueError(f"root must be 'planar' or 'free', got {root!r}")
    body_xml = ""
    for i in reversed(range(n_segments)):
        hx, hy, hz = lengths[i] / 2, widths[i] / 2, height / 2
        joint = root_xml if i == 0 else f'<joint name="joint_{i - 1}"/>'
        pos = "0 0 0" if i == 0 else f"{-lengths[i - 1]} 0 0"
        body_xml = (f'<body name="segment_{i}" pos="{pos}">{joint}'
                    f'<geom name="segment_{i}" class="granular" size="{hx} {hy} {hz}" '
                    f'pos="{-hx} 0 0" mass="{masses[i]}"/>{body_xml}</body>')
    motors = "".join(f'<position name="motor_{i}" joint="joint_{i}" class="servo"/>'
                     for i in range(n_segments - 1))
    xml = f"""
<mujoco model="test_{body}_{shape}_{root}">
  <option timestep="1e-4" gravity="0 0 0"><flag contact="disable"/></option>
  <default>
    <joint type="hinge" axis="0 0 1"/>
    <default class="granular"><geom type="box"/></default>
    <default class="servo"><position kp="{kp}" kv="{kv}"/></default>
  </default>
  <custom><numeric name="sandfish_head_drag" data="{head_drag}"/></custom>
  <worldbody>{body_xml}</worldbody>
  <actuator>{motors}</actuator>
</mujoco>"""
    return Chain(mujoco.MjModel.from_xml_string(xml), xml, lengths, widths, height, kp, kv)


def eq41_targets(lengths: np.ndarray, t: float, amplitude_ratio: float = 0.22,
                 frequency: float = 2.0) -> np.ndarray:
    """Joint targets (rad) of eq. 4.1 at time t (s): theta(s_{i+1}) - theta(s_i).

    ``s_i`` is the arc length (m) from the tail tip to the centre of segment i (head = 0),
    ``theta(s) = atan(2 pi A/lambda cos(2 pi s / L + 2 pi f t))``, one period on the body.
    """
    total = float(np.sum(lengths))
    s = total - (np.cumsum(lengths) - 0.5 * lengths)
    theta = np.arctan(2 * np.pi * amplitude_ratio
                      * np.cos(2 * np.pi * s / total + 2 * np.pi * frequency * t))
    return theta[1:] - theta[:-1]


def start_on_gait(chain: Chain, data: mujoco.MjData, amplitude_ratio=0.22, frequency=2.0):
    """Put the joints on the gait's t = 0 shape, at rest, with ctrl = targets."""
    beta = eq41_targets(chain.lengths, 0.0, amplitude_ratio, frequency)
    for i, b in enumerate(beta):
        jid = mujoco.mj_name2id(chain.model, mujoco.mjtObj.mjOBJ_JOINT, f"joint_{i}")
        data.qpos[chain.model.jnt_qposadr[jid]] = b
    # Align the mean body axis with +x: the head segment points along the wave's tangent.
    total = float(np.sum(chain.lengths))
    s_head = total - 0.5 * chain.lengths[0]
    yaw = np.arctan(2 * np.pi * amplitude_ratio * np.cos(2 * np.pi * s_head / total))
    jid = mujoco.mj_name2id(chain.model, mujoco.mjtObj.mjOBJ_JOINT, "root_yaw")
    if jid >= 0:
        data.qpos[chain.model.jnt_qposadr[jid]] = yaw
    data.ctrl[:] = beta
    mujoco.mj_forward(chain.model, data)


@pytest.fixture(scope="session")
def lp():
    return get_medium("glass-3mm-lp")


@pytest.fixture(scope="session")
def sandfish_chain():
    return chain_xml("sandfish", 50, "uniform", "planar")


@pytest.fixture(scope="session")
def tapered_chain():
    return chain_xml("sandfish", 50, "tapered", "planar")


@pytest.fixture(scope="session")
def robot_chain():
    return chain_xml("robot")
