"""``sandfish plugin-path``: print the absolute path of the native plugin library.

For other tools: MuJoCo's ``simulate`` (copy it into its ``plugin/`` folder), a C program
(``mj_loadPluginLibrary``), a Python process without sandfish
(``mujoco.mj_loadPluginLibrary``). The library is the one built for the installed mujoco from
the current sources (``sandfish.native.installed_library``); where there is none (missing,
another mujoco, stale sources), one line on stderr says why and what to run, exit status 2.
"""

from __future__ import annotations

import sys

from sandfish.native.builder import LibraryNotReady, installed_library


def register(subparsers) -> None:
    p = subparsers.add_parser("plugin-path",
                              help="print the path of the native sandfish.granular plugin library")
    p.set_defaults(func=_plugin_path)


def _plugin_path(args) -> int:
    try:
        path = installed_library()
    except LibraryNotReady as err:
        print(f"sandfish plugin-path: error: {err}", file=sys.stderr)
        return 2
    print(path)
    return 0
