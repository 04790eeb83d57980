"""README.md's code blocks run as written.

Every ```python block runs, on its own, in a fresh interpreter from the repository root. Every
line of a ```sh block that starts with ``sandfish`` is parsed by the real command-line parser
(the commands themselves take minutes to hours: sweeps, DEM drags on a cluster), and every
``make`` target named there exists in the Makefile.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from sandfish.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def _blocks(language: str) -> list[str]:
    return [body for lang, body in BLOCK.findall(README) if lang == language]


def _commands() -> list[str]:
    lines = []
    for body in _blocks("sh"):
        joined = body.replace("\\\n", " ")
        for line in joined.splitlines():
            line = line.split("#", 1)[0].strip()
            if line:
                lines.append(line)
    return lines


PYTHON_BLOCKS = _blocks("python")
COMMANDS = _commands()


def test_readme_has_code_to_check():
    assert len(PYTHON_BLOCKS) >= 8 and len(COMMANDS) >= 10


@pytest.mark.parametrize("index", range(len(PYTHON_BLOCKS)))
def test_python_block_runs(index, tmp_path):
    code = PYTHON_BLOCKS[index]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
           "NUMBA_NUM_THREADS": "1", "SANDFISH_README_TMP": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, f"README python block {index} failed:\n{code}\n{out.stderr}"


def _make_targets() -> set[str]:
    text = (ROOT / "Makefile").read_text()
    return set(re.findall(r"^([A-Za-z][\w-]*):", text, re.M))


@pytest.mark.parametrize("line", COMMANDS)
def test_shell_line_is_a_real_command(line):
    words = shlex.split(line)
    if words[0] == "make":
        assert set(words[1:]) <= _make_targets(), f"{line}: no such make target"
        return
    if words[0] == "sandfish":
        build_parser().parse_args(words[1:])  # exits 2 (SystemExit) on a bad option
        return
    if words[0].endswith("python") or words[0] in ("MUJOCO_GL=egl",):
        script = next(w for w in words if w.endswith(".py") or w.startswith("-m"))
        if script.endswith(".py"):
            assert (ROOT / script).is_file(), f"{line}: {script} does not exist"
        return
    pytest.fail(f"README shell line not recognised (add it to this test): {line}")
