"""Sweeps: deterministic, identical through a Dask cluster, resumable, validated up front."""

from __future__ import annotations

import json

import pytest

from sandfish.cli import main as cli_main
from sandfish.experiments import (
    PointStore,
    SerialExecutor,
    config_from_dict,
    expand,
    kind_available,
    open_executor,
    read_table,
    run_sweep,
)
from sandfish.experiments import runner as runner_module

RFT_SWEEP = {"name": "rft-small", "seed": 7,
             "base": {"kind": "rft", "medium": "glass-3mm-lp"},
             "grid": {"head_drag": [1.0, 0.3], "a_over_lambda": [0.1, 0.2, 0.3]}}
# Two cheap inertia-free points (a quarter cycle, coarse steps): real root solves and fits.
IF_SWEEP = {"name": "if-small", "seed": 7,
            "base": {"kind": "inertia_free", "body": "sandfish", "cycles": 0.5,
                     "steps_per_cycle": 24, "n_segments": 12},
            "grid": {"shape": ["tapered", "uniform"]}}


def _run(spec, store, executor, out=None):
    return run_sweep(config_from_dict(spec), store, executor=executor, out=out, progress=False)


def test_sweep_is_deterministic_and_table_round_trips(tmp_path):
    a = _run(RFT_SWEEP, tmp_path / "a", SerialExecutor(), tmp_path / "out_a")
    b = _run(RFT_SWEEP, tmp_path / "b", SerialExecutor(), tmp_path / "out_b")
    assert a.rows == b.rows and len(a.rows) == 6
    assert (a.table.read_bytes() == b.table.read_bytes())
    # the CSV reads back to the same numbers, bit for bit (floats written with repr)
    assert read_table(a.table) == a.rows
    # seeds are derived from the base seed and the point, and recorded in the sidecar
    side = json.loads(a.sidecar.read_text())
    assert side["seeds"] == {r["point"]: r["seed"] for r in a.rows}
    assert side["complete"] is True and "numpy" in side["versions"]
    other = config_from_dict({**RFT_SWEEP, "seed": 8})
    assert [p.seed for p in expand(other)] != [r["seed"] for r in a.rows]
    # a plausible eta: the flat-head RFT at A/lambda 0.2, near the paper's 0.66 at 0.22 (LP,
    # section 3); tests/test_rft.py holds the RFT to the paper's number
    flat = [r for r in a.rows if r["head_drag"] == 1.0 and r["a_over_lambda"] == 0.2][0]
    assert 0.5 < flat["eta"] < 0.8


def test_process_pool_and_dask_cluster_give_identical_rows(tmp_path):
    pytest.importorskip("dask.distributed")
    serial_rft = _run(RFT_SWEEP, tmp_path / "s", SerialExecutor())
    serial_if = _run(IF_SWEEP, tmp_path / "s", SerialExecutor())
    with open_executor("process", workers=2) as pool:
        pool_if = _run(IF_SWEEP, tmp_path / "p", pool)
    from dask.distributed import LocalCluster

    # a cluster started elsewhere, reached by its address (sandfish sweep --scheduler ADDRESS)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, \
            open_executor("dask", scheduler=cluster.scheduler_address) as ex:
        dask_rft = _run(RFT_SWEEP, tmp_path / "d", ex)
        dask_if = _run(IF_SWEEP, tmp_path / "d", ex)
    assert dask_rft.computed == 6 and dask_if.computed == 2
    assert dask_rft.rows == serial_rft.rows
    assert dask_if.rows == serial_if.rows == pool_if.rows
    assert all(r["eta"] > 0 for r in serial_if.rows)


@pytest.mark.skipif(not kind_available("simulate"), reason="sandfish.swim not available")
def test_simulate_points_are_identical_through_dask(tmp_path):
    pytest.importorskip("dask.distributed")
    # half a cycle at 10 Hz: 500 MuJoCo steps, enough to exercise the whole swimmer
    spec = {"name": "sim-small", "base": {"kind": "simulate", "body": "sandfish",
                                          "frequency": 10.0, "cycles": 0.5,
                                          "transient_cycles": 0.0},
            "grid": {"shape": ["tapered", "uniform"]}}
    serial = _run(spec, tmp_path / "s", SerialExecutor())
    with open_executor("dask", workers=2) as ex:
        remote = _run(spec, tmp_path / "d", ex)
    assert remote.computed == 2 and remote.rows == serial.rows
    assert all("wall_time_s" not in r for r in serial.rows)  # cost is not a result


def test_interrupted_sweep_resumes_without_recomputing(tmp_path, monkeypatch):
    calls = []
    real = runner_module.evaluate

    def interrupting(kind, params, seed):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(params["a_over_lambda"])
        return real(kind, params, seed)

    monkeypatch.setattr(runner_module, "evaluate", interrupting)
    with pytest.raises(KeyboardInterrupt):
        _run(RFT_SWEEP, tmp_path / "store", SerialExecutor(), tmp_path / "out")
    assert len(PointStore(tmp_path / "store").keys()) == 3
    partial = json.loads((tmp_path / "out" / "rft-small.json").read_text())
    assert partial["complete"] is False and partial["finished"] == 3
    assert len(read_table(tmp_path / "out" / "rft-small.csv")) == 3

    calls.clear()
    monkeypatch.setattr(runner_module, "evaluate",
                        lambda k, p, s: (calls.append(p["a_over_lambda"]), real(k, p, s))[1])
    resumed = _run(RFT_SWEEP, tmp_path / "store", SerialExecutor(), tmp_path / "out")
    assert resumed.computed == 3 and resumed.reused == 3 and len(calls) == 3
    fresh = _run(RFT_SWEEP, tmp_path / "fresh", SerialExecutor())
    assert resumed.rows == fresh.rows


@pytest.mark.parametrize("change, key", [
    ({"colour": "red"}, "colour"),
    ({"base": {"kind": "rft", "speed": 1.0}}, "base.speed"),
    ({"grid": {"head_dragg": [1.0]}}, "grid.head_dragg"),
    ({"grid": {"a_over_lambda": []}}, "grid.a_over_lambda"),
    ({"grid": {"a_over_lambda": [0.2, 1.5]}}, "grid.a_over_lambda[1]"),
    ({"base": {"kind": "rft"}, "grid": {"medium": ["glass-3mm-lp", "mud"]}}, "grid.medium[1]"),
    ({"base": {"kind": "rft", "thrust_scale": -1.0}}, "base.thrust_scale"),
    ({"base": {"kind": "warp"}}, "kind"),
    ({"base": {}}, "base.kind"),
    ({"grid": {"a_over_lambda": [0.2, 0.2]}}, "same point twice"),
    ({"seed": -3}, "seed"),
])
def test_bad_configs_are_rejected_naming_the_key(tmp_path, monkeypatch, change, key):
    monkeypatch.setattr(runner_module, "evaluate", lambda *a: pytest.fail("work started"))
    spec = {**RFT_SWEEP, **change}
    with pytest.raises(ValueError, match=key.replace("[", r"\[").replace("]", r"\]")):
        _run(spec, tmp_path / "store", SerialExecutor())
    assert not (tmp_path / "store").exists()


def test_inertia_free_ranges_are_checked_at_the_boundary():
    with pytest.raises(ValueError, match=r"grid.xi\[0\] must be a number in \[0.1, 3\]"):
        config_from_dict({"base": {"kind": "inertia_free"}, "grid": {"xi": [0.0]}})
    with pytest.raises(ValueError, match="base.n_segments must be an integer"):
        config_from_dict({"base": {"kind": "inertia_free", "n_segments": 7.5}})


def test_cli_sweep_runs_resumes_and_rejects_bad_config(tmp_path, capsys):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text('[base]\nkind = "rft"\n[grid]\na_over_lambda = [0.1, 0.2]\n')
    args = ["sweep", str(cfg), "--executor", "serial", "--store", str(tmp_path / "st"),
            "--out", str(tmp_path / "out"), "--no-progress"]
    assert cli_main(args) == 0
    assert "2 computed" in capsys.readouterr().out
    assert cli_main(args) == 0
    assert "0 computed, 2 from the store" in capsys.readouterr().out
    rows = read_table(tmp_path / "out" / "tiny.csv")
    assert [r["a_over_lambda"] for r in rows] == [0.1, 0.2]

    bad = tmp_path / "bad.toml"
    bad.write_text('[base]\nkind = "rft"\n[grid]\na_over_lambda = [0.1, -0.2]\n')
    code = cli_main(["sweep", str(bad), "--store", str(tmp_path / "st2")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "grid.a_over_lambda[1]" in err
    assert not (tmp_path / "st2").exists()


def test_killed_worker_loses_no_finished_point(tmp_path):
    import os
    import signal
    import threading
    import time

    spec = {"name": "kill", "base": {"kind": "inertia_free", "body": "sandfish", "cycles": 0.5,
                                     "steps_per_cycle": 48, "n_segments": 12},
            "grid": {"a_over_lambda": [0.1, 0.14, 0.18, 0.22, 0.26, 0.3, 0.34, 0.38]}}
    store = PointStore(tmp_path / "store")
    killed = []
    with open_executor("process", workers=1) as pool:

        def kill_when_two_are_done():
            deadline = time.monotonic() + 60
            while len(store.keys()) < 2 and time.monotonic() < deadline:
                time.sleep(0.01)
            for pid in list(pool._processes):  # the pool's worker processes
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        watcher = threading.Thread(target=kill_when_two_are_done)
        watcher.start()
        with pytest.raises(RuntimeError, match="failed"):
            _run(spec, store, pool)
        watcher.join()
    assert killed
    finished = store.keys()
    assert 2 <= len(finished) < 8
    resumed = _run(spec, store, SerialExecutor())
    assert resumed.reused == len(finished) and resumed.computed == 8 - len(finished)
    assert resumed.rows == _run(spec, tmp_path / "fresh", SerialExecutor()).rows


def test_a_robot_gait_beyond_the_joint_range_is_refused_before_any_point_runs(tmp_path):
    # Every point's Scenario is built before the first point runs (the kinds' precheck), so a
    # gait the joints cannot follow (the robot at xi 1.6, A/lambda 0.22: 98 deg; section 6),
    # refused on request (joint_limits = "refuse"), is reported with nothing computed or stored.
    spec = {"name": "xi", "base": {"kind": "simulate", "body": "robot", "a_over_lambda": 0.22,
                                   "cycles": 0.5, "transient_cycles": 0.0,
                                   "joint_limits": "refuse"},
            "grid": {"xi": [1.0, 1.6]}}
    with pytest.raises(ValueError, match="joint range"):
        _run(spec, tmp_path / "store", SerialExecutor())
    assert not (tmp_path / "store").exists() or not any((tmp_path / "store").rglob("*.json"))
