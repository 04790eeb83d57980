"""`sandfish export`: the committed models/ are reproducible, their scenes step cleanly, and the
options write variants or are refused naming the option."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from sandfish import kinematics, native
from sandfish.cli import main
from sandfish.models.export import export_files

MODELS = Path(__file__).resolve().parents[1] / "models"
# scene*.xml carry the sandfish.granular plugin, scene_visual*.xml only draw the bed
PLUGIN_SCENES = ["sandfish/scene.xml", "sandfish/scene_tapered.xml", "robot/scene.xml"]
VISUAL_SCENES = ["sandfish/scene_visual.xml", "sandfish/scene_visual_tapered.xml",
                 "robot/scene_visual.xml"]
SCENES = PLUGIN_SCENES + VISUAL_SCENES


def _load(scene):
    if scene in PLUGIN_SCENES:
        native.library()  # registers the plugin (MuJoCo's entry point does it where installed)
    model = mujoco.MjModel.from_xml_path(str(MODELS / scene))
    assert model.nplugin == (1 if scene in PLUGIN_SCENES else 0)
    return model

# Object types whose elements must all carry a name (the world body excepted).
_NAMED = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody", mujoco.mjtObj.mjOBJ_JOINT: "njnt",
    mujoco.mjtObj.mjOBJ_GEOM: "ngeom", mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_ACTUATOR: "nu", mujoco.mjtObj.mjOBJ_CAMERA: "ncam",
    mujoco.mjtObj.mjOBJ_LIGHT: "nlight", mujoco.mjtObj.mjOBJ_KEY: "nkey",
    mujoco.mjtObj.mjOBJ_NUMERIC: "nnumeric", mujoco.mjtObj.mjOBJ_SENSOR: "nsensor",
    mujoco.mjtObj.mjOBJ_TENDON: "ntendon", mujoco.mjtObj.mjOBJ_EQUALITY: "neq",
}


def test_committed_models_match_a_fresh_export(tmp_path):
    assert main(["export", "--out", str(tmp_path)]) == 0
    fresh = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    committed = sorted(p.relative_to(MODELS) for p in MODELS.rglob("*") if p.is_file())
    assert fresh == committed
    for rel in fresh:
        assert (tmp_path / rel).read_bytes() == (MODELS / rel).read_bytes(), rel
    assert main(["export", "--out", str(MODELS), "--check"]) == 0


def test_check_flags_a_stale_file(tmp_path, capsys):
    for rel, text in export_files().items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    (tmp_path / "robot" / "robot.xml").write_text("<mujoco/>\n")
    assert main(["export", "--out", str(tmp_path), "--check"]) == 1
    assert "stale:" in capsys.readouterr().err


def test_export_onto_a_file_is_a_readable_error(tmp_path, capsys):
    target = tmp_path / "models"
    target.write_text("not a folder")
    assert main(["export", "--out", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "out must be a directory" in err[0]


@pytest.mark.parametrize("scene", SCENES)
def test_every_element_is_named(scene):
    model = _load(scene)
    for obj, count in _NAMED.items():
        first = 1 if obj == mujoco.mjtObj.mjOBJ_BODY else 0
        for i in range(first, getattr(model, count)):
            assert mujoco.mj_id2name(model, obj, i), f"unnamed {obj.name} {i} in {scene}"
    assert model.nkey == 1 and model.key(0).name == "home"


@pytest.mark.parametrize("scene", SCENES)
def test_scene_steps_one_second_of_its_gait_without_warnings(scene):
    model = _load(scene)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    steps = int(round(1.0 / model.opt.timestep))
    t = np.arange(1, steps + 1) * model.opt.timestep
    if scene.startswith("sandfish"):
        ctrl = kinematics.sandfish_joint_angles(t, 0.22, 2.0, 50)  # the animal's gait
    else:
        beta_0 = kinematics.robot_beta0_for(0.2, 1.0, 7)
        ctrl = kinematics.robot_joint_angles(t, beta_0, 1.0, 1.0, 7)
    for k in range(steps):
        data.ctrl[:] = ctrl[k]
        mujoco.mj_step(model, data)
    assert [w.number for w in data.warning] == [0] * len(data.warning)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    # The bed is visual: its top sits at the stated burial depth above the body's mid-plane.
    bed = model.geom("bed")
    surface = float(model.numeric("sandfish_bed_surface_z").data[0])
    assert bed.pos[2] + bed.size[2] == pytest.approx(surface)
    assert bed.contype[0] == 0 and bed.conaffinity[0] == 0
    if scene in PLUGIN_SCENES:  # the force acted: it moved the body off its start
        assert np.max(np.abs(data.qfrc_passive)) > 0
        assert np.max(np.abs(data.qpos[:2] - model.qpos0[:2])) > 1e-4


def test_options_write_the_variant_byte_for_byte_reproducibly(tmp_path):
    args = ["export", "--body", "sandfish", "--medium", "glass-3mm-cp", "--n-segments", "20",
            "--root", "free", "--shape", "tapered"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    names = sorted(p.name for p in (tmp_path / "a" / "sandfish").iterdir())
    assert names == ["sandfish_tapered_free.xml", "scene_tapered_free.xml",
                     "scene_visual_tapered_free.xml"]  # no README: not the paper's model
    for name in names:
        a, b = (tmp_path / d / "sandfish" / name for d in "ab")
        assert a.read_bytes() == b.read_bytes()
    assert main([*args, "--out", str(tmp_path / "a"), "--check"]) == 0
    native.library()
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "a/sandfish/scene_tapered_free.xml"))
    assert m.nu == 19 and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and m.nplugin == 1
    text = (tmp_path / "a/sandfish/scene_tapered_free.xml").read_text()
    assert "(glass-3mm-cp)" in text


@pytest.mark.parametrize("args,option", [
    (["--root", "sideways"], "--root"), (["--shape", "round"], "--shape"),
    (["--body", "robot", "--shape", "tapered"], "--shape"), (["--n-segments", "1"],
                                                              "--n-segments"),
    (["--n-segments", "ten"], "--n-segments"), (["--medium", "mud"], "--medium"),
    (["--body", "fish"], "--body")])
def test_bad_option_values_exit_2_naming_the_option(args, option, tmp_path, capsys):
    assert main(["export", "--out", str(tmp_path), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"error: {option}: " in err[0]
    assert not any(tmp_path.iterdir())  # nothing written


def test_bad_values_raise_value_error_naming_the_parameter():
    for kw, name in ((dict(root="x"), "root"), (dict(shape="x"), "shape"),
                     (dict(n_segments=0), "n_segments"), (dict(medium="x"), "medium"),
                     (dict(body="x"), "body")):
        with pytest.raises(ValueError, match=rf"^{name} "):
            export_files(**kw)
