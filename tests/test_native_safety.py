"""The public native API refuses bad arguments with a Python exception, never a signal.

Every public entry point of ``sandfish.native`` that hands memory to C
(:class:`~sandfish.native.NativeImplicitStepper` and its ``run_controls`` / ``step`` / ``run``,
:func:`~sandfish.native.rollout_batch`, :func:`~sandfish.native.granular_generalized`) is
called with one argument mutated at a time: a data made for another model (plugins/granular/
stepper.c indexes the data by the model's sizes and reads the plugin state created with the data),
wrong types, shapes, dtypes, lengths, counts past a C int, NaN/Inf controls, bad dt, solver and
thread counts. The table is :data:`MUTATIONS` (entry point x argument x bad value).

Each case runs in its own process: one driver process (``subprocess.run([sys.executable, "-c",
...])``) builds the models once and forks a child per case, so a case that corrupts memory or
segfaults kills only its child, whose exit status the driver reports (negative: the signal). The
two calls that crashed before these checks (a stepper and a batch handed another model's data)
also run as plain subprocesses of their own. A control case that really segfaults checks that the
harness sees signals.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from sandfish import native

pytestmark = pytest.mark.skipif(not native.available(), reason="native plugin unavailable")

# Names the cases use (built once in the driver, before the forks):
#   sf, rb: plugin models of the sandfish (tapered) and the robot; bare: sandfish without plugin;
#   twin: an independent compile of sf (same sizes, another object); dsf, drb: their data;
#   nu: sf.nu; ok_rows: (5, nu) zeros; S(): a fresh stepper on sf; D(): a fresh MjData(sf).
SETUP = """
import copy, ctypes, json, os, signal, sys
import mujoco
import numpy as np
from sandfish import models, native
sf = native.granular_model("sandfish", shape="tapered")
rb = native.granular_model("robot", "plastic-6mm")
bare = models.build_model("sandfish", shape="tapered")
twin = native.granular_model("sandfish", shape="tapered")
dsf, drb = mujoco.MjData(sf), mujoco.MjData(rb)
dtwin, dbare = mujoco.MjData(twin), mujoco.MjData(bare)
nu = sf.nu
ok_rows = np.zeros((5, nu))
def S():
    return native.NativeImplicitStepper(sf, mujoco.MjData(sf))
def D():
    return mujoco.MjData(sf)
"""

# The valid calls; every mutation below changes one thing in one of them.
VALID = {
    "stepper": "native.NativeImplicitStepper(sf, D(), dt=1e-4, solver='tree')",
    "run_controls": "S().run_controls(ok_rows)",
    "run_controls_none": "S().run_controls(None, 3)",
    "step": "S().step(np.zeros(nu))",
    "run": "S().run(3e-4, lambda t: np.zeros(nu))",
    "run_on_step": "S().run(3e-4, lambda t: np.zeros(nu), on_step=lambda d: None)",
    "rollout_batch": "native.rollout_batch(sf, [D(), D()], np.zeros((2, 4, nu)), dt=1e-4, "
                     "threads=2, solver='dense')",
    "rollout_batch_list": "native.rollout_batch([sf, twin], [D(), mujoco.MjData(twin)], "
                          "np.zeros((2, 4, nu)))",
    "granular_generalized": "mujoco.mj_forward(sf, dsf); native.granular_generalized(sf, dsf)",
}

NAN_AT = "np.where(np.arange(5 * nu).reshape(5, nu) == {k}, np.nan, 0.0)"

# "entry point/argument=bad value" -> (the call's source text, the exception it must raise)
MUTATIONS: dict[str, tuple[str, str]] = {}


def _case(name: str, code: str, expected: str = "ValueError") -> None:
    MUTATIONS[name] = (code, expected)


# --- model / data pairing, every entry point ------------------------------------------------
for label, data in (("robot_data", "drb"), ("twin_data", "dtwin"), ("bare_data", "dbare"),
                    ("copied_robot_data", "copy.copy(drb)"), ("none", "None"),
                    ("model_as_data", "sf"), ("int", "3")):
    _case(f"stepper/data={label}",
          f"native.NativeImplicitStepper(sf, {data}).run_controls(ok_rows)")
    _case(f"granular_generalized/data={label}", f"native.granular_generalized(sf, {data})")
    _case(f"rollout_batch/datas=[{label}]*2",
          f"native.rollout_batch(sf, [{data}, {data}], np.zeros((2, 3, nu)))")
    _case(f"rollout_batch/datas[1]={label}",
          f"native.rollout_batch(sf, [D(), {data}], np.zeros((2, 3, nu)))")
for label, model in (("robot", "rb"), ("twin", "twin"), ("bare", "bare"), ("none", "None"),
                     ("string", "'sandfish'"), ("data_as_model", "dsf")):
    _case(f"stepper/model={label}",
          f"native.NativeImplicitStepper({model}, D()).run_controls(ok_rows)")
    _case(f"granular_generalized/model={label}", f"native.granular_generalized({model}, dsf)")
    _case(f"rollout_batch/models={label}", f"native.rollout_batch({model}, [D()], "
                                           "np.zeros((1, 3, nu)))")
    _case(f"rollout_batch/models[1]={label}", f"native.rollout_batch([sf, {model}], [D(), D()], "
                                              "np.zeros((2, 3, nu)))")
_case("rollout_batch/models=[sf,rb] datas=[D(),D()]",
      "native.rollout_batch([sf, rb], [D(), D()], np.zeros((2, 3, nu)))")
_case("rollout_batch/models=[sf,rb] mixed nu",
      "native.rollout_batch([sf, rb], [D(), mujoco.MjData(rb)], np.zeros((2, 3, nu)))")
_case("granular_generalized/stiffness='no'", "native.granular_generalized(sf, dsf, 'no')")
_case("granular_generalized/bare model and data", "native.granular_generalized(bare, dbare)")

# --- dt and solver: the constructor and the batch -------------------------------------------
for label, v in (("0", "0.0"), ("negative", "-1e-4"), ("nan", "float('nan')"),
                 ("inf", "float('inf')"), ("too_large", "0.5"), ("string", "'1e-4'"),
                 ("bool", "True"), ("none", "None"), ("array", "np.array([1e-4, 1e-4])")):
    _case(f"stepper/dt={label}", f"native.NativeImplicitStepper(sf, D(), dt={v})")
    _case(f"rollout_batch/dt={label}",
          f"native.rollout_batch(sf, [D()], np.zeros((1, 3, nu)), dt={v})")
for label, v in (("lu", "'lu'"), ("none", "None"), ("list", "['tree']"), ("int", "0")):
    _case(f"stepper/solver={label}", f"native.NativeImplicitStepper(sf, D(), solver={v})")
    _case(f"rollout_batch/solver={label}",
          f"native.rollout_batch(sf, [D()], np.zeros((1, 3, nu)), solver={v})")

# --- thread counts ---------------------------------------------------------------------------
for label, v in (("0", "0"), ("negative", "-2"), ("float", "1.5"), ("bool", "True"),
                 ("string", "'2'"), ("past_c_int", "2**32 + 1"), ("none", "None")):
    _case(f"rollout_batch/threads={label}",
          f"native.rollout_batch(sf, [D(), D()], np.zeros((2, 3, nu)), threads={v})")

# --- control rows: run_controls, step, the batch --------------------------------------------
ROWS = {  # name -> (T, nu)-like value that is wrong
    "width+1": "np.zeros((5, nu + 1))",
    "width-1": "np.zeros((5, nu - 1))",
    "one_dim": "np.zeros(nu)",
    "three_dim": "np.zeros((1, 5, nu))",
    "nan_first": NAN_AT.format(k=0),
    "nan_last": NAN_AT.format(k="5 * nu - 1"),
    "inf": "np.full((5, nu), np.inf)",
    "complex": "np.zeros((5, nu), dtype=complex)",
    "bool": "np.zeros((5, nu), dtype=bool)",
    "object": "np.array([[None] * nu] * 5, dtype=object)",
    "strings": "[['0'] * nu] * 5",
    "ragged": "[[0.0] * nu, [0.0]]",
    "scalar": "0.0",
    "fortran_order_nan": "np.asfortranarray(np.where(np.eye(5, nu) > 0, np.nan, 0.0))",
}
for label, rows in ROWS.items():
    _case(f"run_controls/ctrl={label}", f"S().run_controls({rows})")
    # the batch's (B, T, nu) version: the same rows for both rollouts (a list of two)
    _case(f"rollout_batch/ctrl={label}", f"native.rollout_batch(sf, [D(), D()], [{rows}] * 2)")
for label, v in (("width+1", "np.zeros(nu + 1)"), ("row_2d", "np.zeros((1, nu))"),
                 ("nan", "np.full(nu, np.nan)"), ("strings", "['x'] * nu"),
                 ("complex", "np.zeros(nu, dtype=complex)")):
    _case(f"step/ctrl={label}", f"S().step({v})")
_case("rollout_batch/ctrl_batch_too_short", "native.rollout_batch(sf, [D(), D()], "
                                            "np.zeros((1, 3, nu)))")
_case("rollout_batch/ctrl_batch_too_long", "native.rollout_batch(sf, [D(), D()], "
                                           "np.zeros((3, 3, nu)))")
for label, v in (("none", "None"), ("negative", "-1"), ("past_c_int", "2**32 + 1"),
                 ("float", "2.5"), ("bool", "True"), ("string", "'3'")):
    _case(f"run_controls/ctrl=None,n_steps={label}", f"S().run_controls(None, {v})")
_case("run_controls/n_steps!=rows", "S().run_controls(ok_rows, 7)")
_case("run_controls/data.ctrl=nan", "s = S(); s.data.ctrl[:] = np.nan; s.run_controls(None, 2)")
_case("step/data.ctrl=nan", "s = S(); s.data.ctrl[0] = np.inf; s.step()")

# --- run(duration, control, on_step) ---------------------------------------------------------
for label, v in (("negative", "-1.0"), ("nan", "float('nan')"), ("inf", "float('inf')"),
                 ("string", "'1'"), ("past_c_int", "1e9")):
    _case(f"run/duration={label}", f"S().run({v}, lambda t: np.zeros(nu))")
for label, fn in (("wrong_width", "lambda t: np.zeros(nu + 1)"),
                  ("nan", "lambda t: np.full(nu, np.nan)"),
                  ("not_callable", "np.zeros(nu)")):
    _case(f"run/control={label}", f"S().run(3e-4, {fn})")
    _case(f"run/control={label},on_step", f"S().run(3e-4, {fn}, on_step=lambda d: None)")
_case("run/on_step=not_callable", "S().run(3e-4, None, on_step=3)")

# --- read-only state the C code writes into or indexes by ------------------------------------
for attr, v in (("last_forces", "np.zeros(1)"), ("data", "drb"), ("model", "rb"),
                ("dt", "float('nan')"), ("solver", "'lu'")):
    _case(f"stepper.{attr}=reassigned", f"s = S(); s.{attr} = {v}; s.run_controls(ok_rows)",
          expected="AttributeError")

# --- MJCF with the plugin (sandfish/native/scene.py): MuJoCo's compiler runs the plugin's C
# attribute checks (plugins/granular/granular.c); any Python exception, never a signal ("*")
BARE_XML = "'<mujoco><worldbody><body><joint/><geom size=\\'.1\\'/></body></worldbody></mujoco>'"
ATTRS = "native.plugin_attributes('glass-3mm-lp', 0.05)"
for label, code in (
        ("no_segments", f"mujoco.MjModel.from_xml_string(native.add_plugin({BARE_XML}, {{}}))"),
        ("attribute_not_a_number", f"a = {ATTRS}; a['side_cs'] = 'abc'; "
         "mujoco.MjModel.from_xml_string(native.add_plugin(models.model_xml('robot'), a))"),
        ("negative_v_eps", f"a = {ATTRS}; a['v_eps'] = '-1'; "
         "mujoco.MjModel.from_xml_string(native.add_plugin(models.model_xml('robot'), a))"),
        ("not_xml", "native.add_plugin('not xml', {})"),
        ("twice", f"native.add_plugin(native.granular_xml('robot', 'plastic-6mm'), {ATTRS})"),
        ("z_surface_nan", "native.plugin_attributes('glass-3mm-lp', float('nan'))"),
        ("head_drag_11", "native.granular_model('robot', 'plastic-6mm', head_drag=11.0)"),
        ("unknown_medium", "native.granular_model('robot', 'sand')")):
    _case(f"scene/{label}", code, expected="*")

CASE_TIMEOUT_S = 30
DRIVER = SETUP + f"CASE_TIMEOUT_S = {CASE_TIMEOUT_S}\n" + textwrap.dedent("""
cases = json.loads(sys.stdin.read())
out = {}
for name, code in cases.items():
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child runs one case and reports its exception (if any) on the pipe
        os.close(r)
        signal.alarm(CASE_TIMEOUT_S)  # a case that hangs (a corrupted heap's lock) dies of SIGALRM
        status, report = 0, {"exception": None, "message": ""}
        try:
            exec(code, dict(globals()))
        except BaseException as err:
            status = 1
            report = {"exception": type(err).__name__, "message": str(err)}
        os.write(w, json.dumps(report).encode())
        os.close(w)
        os._exit(status)
    os.close(w)
    chunks = []
    while True:
        chunk = os.read(r, 65536)
        if not chunk:
            break
        chunks.append(chunk)
    os.close(r)
    _, wait_status = os.waitpid(pid, 0)
    report = json.loads(b"".join(chunks) or b'{"exception": null, "message": ""}')
    report["returncode"] = os.waitstatus_to_exitcode(wait_status)
    out[name] = report
print(json.dumps(out))
""")


@pytest.fixture(scope="module")
def results():
    cases = {f"valid/{k}": v for k, v in VALID.items()}
    cases.update({k: code for k, (code, _) in MUTATIONS.items()})
    cases["control/segfault"] = "ctypes.string_at(0)"
    proc = subprocess.run([sys.executable, "-c", DRIVER], input=json.dumps(cases),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_harness_sees_a_segfault(results):
    assert results["control/segfault"]["returncode"] < 0


@pytest.mark.parametrize("name", sorted(VALID))
def test_valid_calls_run(name, results):
    r = results[f"valid/{name}"]
    assert r["returncode"] == 0, r


@pytest.mark.parametrize("name", sorted(MUTATIONS))
def test_bad_argument_raises_not_crashes(name, results):
    r = results[name]
    assert r["returncode"] >= 0, f"{name}: killed by signal {-r['returncode']}"
    expected = MUTATIONS[name][1]
    assert r["returncode"] == 1 and r["exception"] and expected in ("*", r["exception"]), r


def test_value_errors_name_the_argument(results):
    # each ValueError message names what was wrong: the argument (or the data/model pairing)
    words = ("model", "data", "dt", "solver", "threads", "ctrl", "n_steps", "duration",
             "control", "on_step", "stiffness")
    vague = {k: r["message"] for k, r in results.items()
             if r["exception"] == "ValueError" and not k.startswith("scene/")
             and not any(w in r["message"] for w in words)}
    assert not vague


# The two calls that aborted the process before the checks (glibc malloc assertion, SIGSEGV),
# each in a plain subprocess of its own.
CRASHERS = {
    "stepper_with_robot_data": "s = native.NativeImplicitStepper(sf, drb); "
                               "s.run_controls(np.zeros((10, nu)))",
    "batch_with_robot_data": "native.rollout_batch(sf, [drb, mujoco.MjData(rb)], "
                             "np.zeros((2, 10, nu)))",
}


@pytest.mark.parametrize("name", sorted(CRASHERS))
def test_former_crashers_raise_value_error_in_a_subprocess(name):
    proc = subprocess.run([sys.executable, "-c", SETUP + CRASHERS[name]], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])
    assert "ValueError" in proc.stderr and "made for another MjModel" in proc.stderr
