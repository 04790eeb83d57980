"""Write the Menagerie-style model folders ``models/sandfish`` and ``models/robot``.

Each folder holds the model XML (the body alone) and, per model, two scenes including it with
the granular bed: ``scene*.xml`` with the ``sandfish.granular`` plugin configured for the
body's medium (the force acts; :mod:`sandfish.native.export`), and ``scene_visual*.xml`` with
the bed drawn only (it opens in plain MuJoCo, without the plugin). The default export (the
paper's bodies in their media) adds a README with the numbered derivation. All files are
generated, written atomically and identical byte for byte on every run.
"""

from __future__ import annotations

from pathlib import Path

from sandfish.io import write_text_atomic
from sandfish.media import get_medium
from sandfish.models import constants as C
from sandfish.models.bodies import BODIES, body_spec
from sandfish.models.mjcf import model_filename, spec_model_xml, spec_scene_xml
from sandfish.models.readme import robot_readme, sandfish_readme
from sandfish.models.spec import BodySpec

__all__ = ["SANDFISH_SHAPES", "scene_filename", "export_files", "export_models"]

SANDFISH_SHAPES = C.SHAPES  # both are exported unless one is asked for


def scene_filename(spec: BodySpec, visual: bool = False) -> str:
    """``scene<suffix>.xml`` (with the plugin) or ``scene_visual<suffix>.xml`` (bed drawn only),
    the suffix that of :func:`model_filename` (``_tapered``, ``_free``, ...)."""
    suffix = model_filename(spec)[len(spec.name):-len(".xml")]
    return f"scene{'_visual' if visual else ''}{suffix}.xml"


def _check_options(body, medium, shape) -> tuple[str, ...]:
    if body is None:
        bodies = tuple(BODIES)
    elif body in BODIES:
        bodies = (body,)
    else:
        raise ValueError(f"body must be one of {', '.join(BODIES)} (or None for both), "
                         f"got {body!r}")
    if shape is not None:
        if shape not in SANDFISH_SHAPES:
            raise ValueError(f"shape must be one of {', '.join(SANDFISH_SHAPES)} (the sandfish "
                             f"only), got {shape!r}")
        if "sandfish" not in bodies:
            raise ValueError(f"shape applies to the sandfish only, got shape={shape!r} with "
                             f"body={body!r}")
    if medium is not None:
        get_medium(medium)  # ValueError naming the presets
    return bodies


def export_files(body: str | None = None, *, medium=None, n_segments: int | None = None,
                 root: str = "planar", shape: str | None = None) -> dict[str, str]:
    """Relative path (``<body>/<file>``) -> text of every exported file (nothing is written).

    Args:
      body: "sandfish", "robot", or None (both).
      medium: preset name or Medium of the plugin scenes; None: each body's own
        (:data:`sandfish.native.export.SCENE_MEDIUM`).
      n_segments: segments of every exported body, integer in [2, 200]; None: each body's
        default (50 sandfish, 7 robot).
      root: "planar" or "free" (:func:`sandfish.models.body_spec`).
      shape: the sandfish's "uniform" or "tapered" only; None: both.
    Raises:
      ValueError: a bad value, naming the parameter and what is allowed.
    """
    from sandfish.native.export import SCENE_MEDIUM, SCENE_TIMESTEP, scene_granular_xml

    files: dict[str, str] = {}
    for name in _check_options(body, medium, shape):
        med = get_medium(SCENE_MEDIUM[name] if medium is None else medium)
        shapes = (None,) if name != "sandfish" else (shape,) if shape else SANDFISH_SHAPES
        specs = [body_spec(name, n_segments=n_segments, shape=s, root=root) for s in shapes]
        folder = {}
        for s, spec in zip(shapes, specs, strict=True):
            model = model_filename(spec)
            folder[model] = spec_model_xml(spec)
            folder[scene_filename(spec)] = scene_granular_xml(
                name, s, med, n_segments=n_segments, root=root)
            folder[scene_filename(spec, visual=True)] = spec_scene_xml(spec, model)
        default_n = C.SANDFISH_SEGMENTS if name == "sandfish" else C.ROBOT_SEGMENTS
        if (shape is None and n_segments in (None, default_n) and root == "planar"
                and med.name == SCENE_MEDIUM[name]):  # the paper's bodies: the README's
            listed = sorted(folder)
            dt = SCENE_TIMESTEP[name]
            folder["README.md"] = (sandfish_readme(*specs, listed, med.name, dt)
                                   if name == "sandfish" else
                                   robot_readme(specs[0], listed, med.name, dt))
        files.update({f"{name}/{k}": v for k, v in sorted(folder.items())})
    return files


def export_models(out: str | Path, **options) -> list[Path]:
    """Write every exported file under ``out`` (e.g. ``models/``); returns the paths written.

    ``options`` are those of :func:`export_files` (body, medium, n_segments, root, shape).
    """
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise ValueError(f"out must be a directory, got the file {str(root)!r}")
    written = []
    for rel, text in export_files(**options).items():
        written.append(write_text_atomic(root / rel, text))
    return written
