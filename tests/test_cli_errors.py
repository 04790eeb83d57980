"""Every expected failure of the ``sandfish`` command is one stderr line with a non-zero exit.

Bad output paths, missing / malformed input files and out-of-range numbers (negative numbers in
every textual form) exit 2 with one line naming the option or file, before any work
(sandfish/cli/__init__.py, sandfish/cli/paths.py); a run that goes unstable says what to
change; SIGTERM writes a sweep's partial table like Ctrl-C; pool workers die with the sweep.
"""

from __future__ import annotations

import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from contextlib import redirect_stderr
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sandfish.cli import build_parser
from sandfish.cli import main as cli_main
from sandfish.experiments import read_table
from sandfish.experiments import runner as runner_module

REPO = Path(__file__).resolve().parents[1]
TINY_SWEEP = '[base]\nkind = "rft"\n[grid]\na_over_lambda = [0.1, 0.2]\n'


def _cli(argv, capsys) -> tuple[int, list[str]]:
    """Exit code and stderr lines of ``sandfish ARGV`` run in this process."""
    try:
        code = cli_main(argv)
    except SystemExit as exit_:  # argparse's usage errors
        code = exit_.code
    return code, capsys.readouterr().err.splitlines()


@pytest.fixture
def files(tmp_path):
    """Inputs good and bad: a sweep config, a plain file, a folder, broken TOML and JSON."""
    f = {"dir": tmp_path / "folder", "file": tmp_path / "plain.txt",
         "toml": tmp_path / "tiny.toml", "bad_toml": tmp_path / "bad.toml",
         "bin": tmp_path / "binary.toml", "bad_json": tmp_path / "bad.json",
         "bin_json": tmp_path / "binary.json", "list_json": tmp_path / "list.json",
         "base3": tmp_path / "base3.toml", "nested": tmp_path / "nested.toml",
         "missing": tmp_path / "nonexist.toml"}
    f["dir"].mkdir()
    f["file"].write_text("not a folder\n")
    f["toml"].write_text(TINY_SWEEP)
    f["bad_toml"].write_text("[base\nkind = rft\n")
    f["bin"].write_bytes(bytes(range(256)))
    f["bad_json"].write_text('{"name": "m", "side": ')
    f["bin_json"].write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    f["list_json"].write_text("[1, 2]\n")
    f["base3"].write_text("base = 3\n")
    f["nested"].write_text('[base]\nkind = "rft"\n[grid]\na_over_lambda = [[0.1], 0.2]\n')
    return {k: str(v) for k, v in f.items()}


# (argv with {placeholders} from the files fixture, text the one line must hold)
BAD_INVOCATIONS = [
    # outputs that cannot be written, checked before any work
    ("sweep {toml} --out {file} --executor serial --store {tmp}/st", "--out"),
    ("sweep {toml} --out {file}/sub --executor serial --store {tmp}/st", "--out"),
    ("sweep {toml} --out {tmp}/o --executor serial --store {file}", "--store"),
    ("sweep {toml} --out {tmp}/o --executor serial --store {file}/st", "--store"),
    ("sweep {toml} --out {tmp}/clash --executor serial --store {tmp}/st", "tiny.csv"),
    ("figure fig6a --out {file} --store {tmp}/st", "--out"),
    ("figure fig6a --out {tmp}/o --store {file}", "--store"),
    ("reproduce --out {dir} --store {tmp}/st --figures {tmp}/f", "--out"),
    ("reproduce --out {file}/R.md --store {tmp}/st --figures {tmp}/f", "--out"),
    ("reproduce --out {tmp}/R.md --store {tmp}/st --figures {file}", "--figures"),
    ("reproduce --out {tmp}/R.md --store {file} --figures {tmp}/f", "--store"),
    ("demo --out {file}", "--out"),
    ("demo --out {file}/sub", "--out"),
    ("swim --plot {dir}", "--plot"),
    ("swim --plot {tmp}/no/such/x.png", "--plot"),
    ("rft curve --out {dir} --points 3", "--out"),
    ("rft curve --out {file}/x.png --points 3", "--out"),
    ("rft curve --out {tmp}/x.png --csv {dir} --points 3", "--csv"),
    # inputs: missing, a folder, malformed, binary, the wrong shape
    ("sweep {missing} --store {tmp}/st", "nonexist.toml"),
    ("sweep {dir} --store {tmp}/st", "is a directory"),
    ("sweep {bad_toml} --store {tmp}/st", "bad.toml"),
    ("sweep {bin} --store {tmp}/st", "binary.toml"),
    ("sweep {file} --store {tmp}/st", "plain.txt"),
    ("sweep {base3} --store {tmp}/st", "base must be a table"),
    ("sweep {nested} --store {tmp}/st", "grid.a_over_lambda[0]"),
    ("rft eta --medium-file {missing}", "--medium-file"),
    ("rft eta --medium-file {dir}", "--medium-file"),
    ("rft eta --medium-file {bad_json}", "bad.json"),
    ("rft eta --medium-file {bin_json}", "binary.json"),
    ("rft eta --medium-file {list_json}", "list.json"),
    ("swim --medium-file {bad_json}", "bad.json"),
    # numbers: negative in every form is a value (then range-checked), never a flag
    ("swim --frequency -inf", "frequency must be a number in (0, 20] Hz"),
    ("swim --frequency -1e-3", "got -0.001"),
    ("swim --frequency -1E+2", "got -100.0"),
    ("swim --frequency nan", "frequency must be"),
    ("swim --frequency 1e400", "got inf"),
    ("swim --depth -1e-3", "depth must be"),
    ("swim --dt -.5e-4", "dt must be"),
    ("swim --cycles -Infinity", "cycles must be"),
    ("swim --xi=-0.5", "xi must be"),
    ("swim --n-segments -1e3", "invalid int value: '-1e3'"),
    ("swim --n-segments -3", "n_segments must be"),
    ("swim --samples-per-cycle 1.5", "invalid int value"),
    ("swim --dive-angle-deg -1e9", "dive_angle_deg must be"),
    ("swim --frequency", "--frequency: expected one argument"),
    ("rft eta --a-over-lambda -1e-3", "a_over_lambda must"),
    ("rft eta --head-drag -inf", "head_drag must"),
    ("rft curve --out {tmp}/x.png --points -5", "points must"),
    ("sweep {toml} --workers -1 --store {tmp}/st", "workers must be"),
    ("sweep {toml} --workers 1e3 --store {tmp}/st", "invalid int value"),
    ("dem swim --bed-margin 0.5 --out {tmp}/ds", "margin must lie in [1, 4], got 0.5"),
    ("dem swim --bed-margin nan --out {tmp}/ds", "margin must lie in"),
    ("dem swim --mode paper --bed-margin 2 --out {tmp}/ds", "margin must be 1 in the paper mode"),
    ("dem swim --body robot --smooth-taper --out {tmp}/ds",
     "smooth_taper applies to the tapered sandfish only"),
    ("dem swim --body sandfish --shape uniform --smooth-taper --out {tmp}/ds",
     "smooth_taper applies to the tapered sandfish only"),
]


@pytest.mark.parametrize("template, named", BAD_INVOCATIONS)
def test_bad_invocation_is_one_line_exit_2_before_any_work(template, named, files, tmp_path,
                                                           capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "clash" / "tiny.csv").mkdir(parents=True)  # where the table would go
    monkeypatch.setattr(runner_module, "evaluate", lambda *a: pytest.fail("work started"))
    argv = template.format(tmp=tmp_path, **files).split()
    code, err = _cli(argv, capsys)
    assert code == 2, err
    assert len(err) == 1, err
    assert named in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "st").exists()  # nothing written before the check


# options whose every negative value is out of range: (subcommand, option)
_POSITIVE_OPTIONS = [("swim", o) for o in ("--a-over-lambda", "--frequency", "--xi", "--cycles",
                                           "--transient-cycles", "--depth", "--dt", "--v-eps",
                                           "--head-drag", "--head-stress-factor")] + \
                    [("rft eta", o) for o in ("--a-over-lambda", "--head-drag",
                                              "--thrust-scale")]
_FORMS = (repr, "{:e}".format, "{:E}".format, "{:g}".format, "{:.3f}".format, "{:+.2e}".format)


@settings(max_examples=120, deadline=None, database=None)
@given(target=st.sampled_from(_POSITIVE_OPTIONS),
       value=st.floats(max_value=-1e-300, allow_nan=False) | st.just(-math.inf),
       form=st.sampled_from(_FORMS), joined=st.booleans())
def test_negative_numbers_in_any_form_are_values(target, value, form, joined):
    command, option = target
    text = form(value)
    if float(text) == 0.0:  # rounded to zero by the format: in range for some options
        return
    argv = [*command.split(), f"{option}={text}" if joined else option, *([] if joined
                                                                        else [text])]
    args = build_parser().parse_args(argv)  # never "expected one argument"
    assert getattr(args, option[2:].replace("-", "_")) == float(text)
    buf = io.StringIO()
    with redirect_stderr(buf):  # capsys is per test, not per hypothesis example
        code = cli_main(argv)
    lines = buf.getvalue().splitlines()
    assert code == 2 and len(lines) == 1
    assert f"{option[2:].replace('-', '_')} must" in lines[0], lines  # the range, not usage


def test_negative_values_in_range_are_accepted():
    parser = build_parser()
    assert parser.parse_args(["swim", "--dive-angle-deg", "-1.5e1"]).dive_angle_deg == -15.0
    dem = parser.parse_args(["dem", "rod-drag", "--out", "x.csv", "--angles", "-1e1", "-inf",
                             "30"])
    assert dem.angles[0] == -10.0 and dem.angles[1] == -math.inf and dem.angles[2] == 30.0
    with pytest.raises(SystemExit):  # an unknown option is still an error, not a value
        parser.parse_args(["swim", "--frequency", "-x"])


# --- runs that fail in an expected way ------------------------------------------------------

def _unstable_errors():
    from sandfish.native.loader import NativeUnavailable
    from sandfish.native.stepper import status_error
    from sandfish.stepper import SimulationError

    return [
        (SimulationError("state became NaN/Inf at step 9 (t = 0.0009 s, first bad dof 2)"),
         "lower --dt"),
        (status_error(3, 1234, 0.1234), "lower --dt"),  # native: singular matrix
        (np.linalg.LinAlgError("Singular matrix"), "lower --dt"),
        (NativeUnavailable("no compiler\nsecond line"), "--stepper python"),
    ]


def test_expected_run_failures_are_one_line_with_what_to_change(capsys, monkeypatch):
    from sandfish import swim

    for error, hint in _unstable_errors():
        def failing(*args, _error=error, **kwargs):
            raise _error

        monkeypatch.setattr(swim, "simulate", failing)
        code, err = _cli(["swim", "--cycles", "0.5"], capsys)
        assert code == 2 and len(err) == 1, err
        assert hint in err[0] and type(error).__name__ in err[0]
    # a bug still shows its traceback
    monkeypatch.setattr(swim, "simulate", lambda *a, **k: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        cli_main(["swim", "--cycles", "0.5"])


def test_robot_driven_into_its_joint_limits_runs_against_them(capsys):
    # The robot at A/lambda = 0.5, 5 Hz, 1 m deep, dt = 1 ms reaches its +-90 deg joint limit
    # at t = 0.078 s. The stable step takes the limit's force from MuJoCo's solver (it refused
    # such a run before): it completes, and says what the gait exceeds and that its servos ran
    # at their torque limit, a note line each.
    code, err = _cli(["swim", "--body", "robot", "--a-over-lambda", "0.5", "--frequency", "5",
                      "--depth", "1", "--dt", "1e-3", "--cycles", "0.5",
                      "--transient-cycles", "0"], capsys)
    assert code == 0 and len(err) == 2, err
    assert "note: the gait exceeds the robot's joint speed" in err[0]
    assert "note: a servo sat at its 2.94 N m torque limit" in err[1]


def test_both_swimming_commands_note_a_gait_beyond_the_servos():
    # the seven-segment robot at A/lambda 0.2 and 2 Hz asks 11.3 rad/s of servos rated 7.48
    # rad/s (models/robot/README.md: the gait stays below it up to 1.32 Hz); `sandfish dem swim`
    # prints the same notes as `sandfish swim`
    from sandfish.cli.gait_notes import gait_notes
    from sandfish.scenario import Scenario

    fast = Scenario("robot", "plastic-6mm", 0.2, 2.0, n_segments=7)
    speed, torque = gait_notes("sandfish dem swim", fast, 0.25)
    assert speed == ("sandfish dem swim: note: the gait exceeds the robot's joint speed: needs "
                     "11.3 rad/s, the servos are rated 7.48 rad/s")
    assert torque.startswith("sandfish dem swim: note: a servo sat at its 2.94 N m torque "
                             "limit in 25 % of the samples")
    assert gait_notes("sandfish swim", fast.replace(frequency=1.0), 0.0) == []


def test_sweep_whose_point_goes_unstable_is_one_line(files, tmp_path, capsys, monkeypatch):
    from sandfish.stepper import SimulationError

    def unstable(kind, params, seed):
        raise SimulationError("state became NaN/Inf at step 12 (t = 0.0012 s, first bad dof 3)")

    monkeypatch.setattr(runner_module, "evaluate", unstable)
    code, err = _cli(["sweep", files["toml"], "--executor", "serial", "--no-progress",
                      "--store", str(tmp_path / "st"), "--out", str(tmp_path / "o")], capsys)
    assert code == 1 and len(err) == 1, err
    assert "2 point(s) failed" in err[0] and "lower dt or depth" in err[0]


# --- processes: SIGTERM, SIGKILL --------------------------------------------------------------

SLOW_SWEEP = ('[base]\nkind = "inertia_free"\nbody = "sandfish"\ncycles = 2.0\n'
              'steps_per_cycle = 240\nn_segments = 12\n'
              '[grid]\na_over_lambda = [0.1, 0.14, 0.18, 0.22, 0.26, 0.3, 0.34, 0.38]\n')


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start_sweep(tmp_path):
    cfg = tmp_path / "slow.toml"
    cfg.write_text(SLOW_SWEEP)
    # stderr to a file, not a pipe: a worker that outlived the sweep would hold a pipe open
    with open(tmp_path / "stderr.txt", "w") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "sandfish.cli", "sweep", str(cfg), "--workers", "2",
             "--no-progress", "--store", str(tmp_path / "store"), "--out",
             str(tmp_path / "out")], stdout=subprocess.DEVNULL, stderr=err,
            env={**os.environ, "PYTHONPATH": str(REPO), "NUMBA_NUM_THREADS": "1"})
    points = tmp_path / "store" / "points"
    deadline = time.monotonic() + 120
    while not list(points.glob("*.json")):  # workers are up and computing
        assert proc.poll() is None, (tmp_path / "stderr.txt").read_text()
        assert time.monotonic() < deadline, "no point finished in 120 s"
        time.sleep(0.1)
    workers = [c for c in _children(proc.pid)
               if b"resource_tracker" not in Path(f"/proc/{c}/cmdline").read_bytes()]
    return proc, workers


def _gone_within(pids, seconds) -> None:
    """Assert the processes ``pids`` end within ``seconds``; kill the ones left (this test's)."""
    t0 = time.monotonic()
    while any(_alive(p) for p in pids) and time.monotonic() - t0 < seconds:
        time.sleep(0.05)
    left = [p for p in pids if _alive(p)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"workers {left} outlived their sweep by {seconds} s"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_of_a_sweep_takes_its_workers_with_it(tmp_path):
    proc, workers = _start_sweep(tmp_path)
    proc.kill()
    proc.wait(timeout=30)
    _gone_within(workers, 5.0)
    assert len(workers) == 2


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigterm_writes_the_partial_table_and_stops_the_workers(tmp_path):
    proc, workers = _start_sweep(tmp_path)
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=30)
    finally:
        _gone_within(workers, 5.0)
    assert len(workers) == 2
    err = (tmp_path / "stderr.txt").read_text()
    assert proc.returncode == 143, err
    assert err.strip().splitlines()[-1] == "sandfish sweep: terminated (SIGTERM)"
    side = json.loads((tmp_path / "out" / "slow.json").read_text())
    assert side["complete"] is False and 1 <= side["finished"] < 8
    assert len(read_table(tmp_path / "out" / "slow.csv")) == side["finished"]
