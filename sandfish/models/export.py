"""Write the Menagerie-style model folders ``models/sandfish`` and ``models/robot``.

Each folder holds the model XML (the body alone), a ``scene.xml`` including it with the granular
bed, and a README with the numbered derivation. All files are generated, written atomically and
identical byte for byte on every run.
"""

from __future__ import annotations

from pathlib import Path

from sandfish.io import write_text_atomic
from sandfish.models.bodies import body_spec
from sandfish.models.mjcf import model_filename, spec_model_xml, spec_scene_xml
from sandfish.models.readme import robot_readme, sandfish_readme

__all__ = ["export_files", "export_models"]


def export_files() -> dict[str, str]:
    """Relative path -> text of every exported file (nothing is written)."""
    from sandfish.native.export import scene_granular_files  # scenes carrying the plugin

    files: dict[str, str] = {}
    granular = scene_granular_files()
    uniform = body_spec("sandfish", shape="uniform")
    tapered = body_spec("sandfish", shape="tapered")
    for spec, scene in ((uniform, "scene.xml"), (tapered, "scene_tapered.xml")):
        name = model_filename(spec)
        files[f"sandfish/{name}"] = spec_model_xml(spec)
        files[f"sandfish/{scene}"] = spec_scene_xml(spec, name)
    files.update({k: v for k, v in granular.items() if k.startswith("sandfish/")})
    listed = sorted(Path(p).name for p in files)
    files["sandfish/README.md"] = sandfish_readme(uniform, tapered, listed)
    robot = body_spec("robot")
    name = model_filename(robot)
    files[f"robot/{name}"] = spec_model_xml(robot)
    files["robot/scene.xml"] = spec_scene_xml(robot, name)
    robot_granular = {k: v for k, v in granular.items() if k.startswith("robot/")}
    files.update(robot_granular)
    files["robot/README.md"] = robot_readme(
        robot, sorted([name, "scene.xml", *(Path(k).name for k in robot_granular)]))
    return files


def export_models(out: str | Path) -> list[Path]:
    """Write every exported file under ``out`` (e.g. ``models/``); returns the paths written."""
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise ValueError(f"out must be a directory, got the file {str(root)!r}")
    written = []
    for rel, text in export_files().items():
        written.append(write_text_atomic(root / rel, text))
    return written
