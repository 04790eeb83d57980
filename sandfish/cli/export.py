"""``sandfish export --out models/``: write the Menagerie-style model folders.

Per model, ``scene*.xml`` carries the ``sandfish.granular`` plugin (the force acts) and
``scene_visual*.xml`` only draws the bed (it opens in MuJoCo without the plugin): both are
always written, so the committed ``models/`` does not depend on how export was called, and a
user without sandfish still has a scene that opens. ``--body``, ``--medium``, ``--n-segments``,
``--root`` and ``--shape`` write variants (``sandfish.models.export.export_files``). ``--check``
writes nothing and exits 1 if any file under ``--out`` differs from what would be generated
(for CI: the committed ``models/`` must be reproducible byte for byte).
"""

from __future__ import annotations

import sys
from pathlib import Path

from sandfish.models.export import export_files, export_models

# option -> parameter of export_files; a ValueError naming the parameter is reported with the
# option's name.
_OPTIONS = {"--body": "body", "--medium": "medium", "--n-segments": "n_segments",
            "--root": "root", "--shape": "shape"}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="write models/sandfish and models/robot (MJCF, scenes, README)")
    p.add_argument("--out", default="models", help="output folder (default: models)")
    p.add_argument("--body", default=None, help="sandfish or robot (default: both)")
    p.add_argument("--medium", default=None,
                   help="medium preset of the plugin scenes (default: glass-3mm-lp for the "
                   "sandfish, plastic-6mm for the robot; see sandfish.media.MEDIA)")
    p.add_argument("--n-segments", type=_integer, default=None,
                   help="segments, 2 to 200 (default: 50 sandfish, 7 robot)")
    p.add_argument("--root", default="planar", help="planar (default) or free")
    p.add_argument("--shape", default=None,
                   help="sandfish only: uniform or tapered (default: both)")
    p.add_argument("--check", action="store_true",
                   help="compare with the files under --out instead of writing; exit 1 if stale")
    p.set_defaults(func=_export)


def _integer(text: str):
    try:
        return int(text)
    except ValueError:
        return text  # export_files rejects it, naming n_segments


def _with_options(function, args, *positional):
    """``function(*positional, **options)``, a ValueError naming the option as typed."""
    options = {param: getattr(args, param) for param in _OPTIONS.values()}
    try:
        return function(*positional, **options)
    except ValueError as err:
        message = str(err)
        for option, param in _OPTIONS.items():
            if message.startswith(f"{param} "):
                raise ValueError(f"{option}: {message}") from None
        raise


def _export(args) -> int:
    out = Path(args.out)
    if not args.check:
        for path in _with_options(export_models, args, out):
            print(path)
        return 0
    stale = [rel for rel, text in _with_options(export_files, args).items()
             if not (out / rel).is_file() or (out / rel).read_text() != text]
    for rel in stale:
        print(f"stale: {out / rel}", file=sys.stderr)
    return 1 if stale else 0
