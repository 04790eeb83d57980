"""``sandfish export --out models/``: write the Menagerie-style model folders.

``--check`` writes nothing and exits 1 if any file under ``--out`` differs from what would be
generated (for CI: the committed ``models/`` must be reproducible byte for byte).
"""

from __future__ import annotations

import sys
from pathlib import Path

from sandfish.models.export import export_files, export_models


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="write models/sandfish and models/robot (MJCF, scene, README)")
    p.add_argument("--out", default="models", help="output folder (default: models)")
    p.add_argument("--check", action="store_true",
                   help="compare with the files under --out instead of writing; exit 1 if stale")
    p.set_defaults(func=_export)


def _export(args) -> int:
    out = Path(args.out)
    if not args.check:
        for path in export_models(out):
            print(path)
        return 0
    stale = [rel for rel, text in export_files().items()
             if not (out / rel).is_file() or (out / rel).read_text() != text]
    for rel in stale:
        print(f"stale: {out / rel}", file=sys.stderr)
    return 1 if stale else 0
