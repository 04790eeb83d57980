"""The sweep store reuses a point only if the file proves itself; sweeps share a store safely.

Byte-level corruptions of a stored point (sandfish/experiments/store.py, sandfish/integrity.py)
are drawn by hypothesis: every one is recomputed and named, none is reused, none is a
traceback. Two sweeps into one store compute every point once (sandfish/locking.py).
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sandfish.experiments import PointStore, SerialExecutor, config_from_dict, expand, run_sweep
from sandfish.experiments import runner as runner_module
from sandfish.integrity import (
    IntegrityError,
    content_key,
    read_sealed,
    seal,
    sealed_text,
    verify_sealed,
    write_sealed,
)
from sandfish.locking import FileLock

REPO = Path(__file__).resolve().parents[1]
RFT_SWEEP = {"name": "rft-pair", "seed": 3, "base": {"kind": "rft"},
             "grid": {"a_over_lambda": [0.15, 0.25]}}
CONFIG = config_from_dict(RFT_SWEEP)
POINTS = expand(CONFIG)


def _run(store):
    return run_sweep(CONFIG, store, executor=SerialExecutor(), progress=False)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """A store holding both points, and the rows they give."""
    root = tmp_path_factory.mktemp("pristine")
    res = _run(root)
    assert res.computed == 2
    return root, res.rows


def _point_file(root, i=0) -> Path:
    return PointStore(root).path(POINTS[i].key)


def _damage(raw: bytes, other: bytes, how, data) -> bytes:
    """One corruption of a point file's bytes (``other``: the other point's file)."""
    n = len(raw)
    if how == "truncate":
        return raw[:data.draw(st.integers(0, n - 1), label="keep bytes")]
    if how == "flip":
        i = data.draw(st.integers(0, n - 1), label="byte")
        mask = data.draw(st.integers(1, 255), label="xor mask")
        return raw[:i] + bytes([raw[i] ^ mask]) + raw[i + 1:]
    if how == "insert":
        i = data.draw(st.integers(0, n), label="at")
        return raw[:i] + data.draw(st.binary(min_size=1, max_size=4), label="bytes") + raw[i:]
    if how == "delete":
        i = data.draw(st.integers(0, n - 1), label="at")
        return raw[:i] + raw[i + data.draw(st.integers(1, 8), label="length"):]
    if how == "other point":
        return other
    if how == "binary":
        return data.draw(st.binary(max_size=64), label="bytes")
    record = json.loads(raw)
    if how == "edit value":  # a value changed by hand, the file otherwise as sandfish writes it
        value = data.draw(st.sampled_from([123.0, math.nan, math.inf, -record["metrics"]["eta"],
                                           0.0, None, "0.5"]), label="new eta")
        record["metrics"]["eta"] = value
        return (json.dumps(record, indent=2, sort_keys=True) + "\n").encode()
    # "resealed": a valid checksum over a record of another point (what it was computed from
    # changed: the key, kind, parameters, seed or code fingerprint)
    field = data.draw(st.sampled_from(["key", "kind", "params", "seed", "code"]), label="field")
    record.pop("checksum")
    record[field] = {"key": "0" * 16, "kind": "inertia_free", "seed": record["seed"] + 1,
                     "code": "older-code00", "params": {**record["params"],
                                                        "a_over_lambda": 0.2}}[field]
    return sealed_text(record).encode()


CORRUPTIONS = ["truncate", "flip", "insert", "delete", "other point", "binary", "edit value",
               "resealed"]


@settings(max_examples=300, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(how=st.sampled_from(CORRUPTIONS), which=st.integers(0, 1), data=st.data())
def test_every_corruption_of_a_point_file_is_recomputed_and_named(pristine, how, which, data):
    root, rows = pristine
    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp) / "store"
        shutil.copytree(root, store)
        target = _point_file(store, which)
        damaged = _damage(target.read_bytes(), _point_file(store, 1 - which).read_bytes(), how,
                          data)
        target.write_bytes(damaged)
        res = _run(store)
        assert (res.computed, res.reused) == (1, 1)  # the damaged point, and only it
        assert [path for path, _ in res.rejected] == [str(target)]
        assert res.rows == rows  # the table is what a clean store gives
        assert PointStore(store).load(POINTS[which])["key"] == POINTS[which].key  # whole again


def test_every_truncation_and_every_bit_flip_is_rejected(pristine, tmp_path):
    root, _ = pristine
    raw = _point_file(root).read_bytes()
    point = POINTS[0]
    expect = {"key": point.key, "kind": point.kind, "params": point.params, "seed": point.seed,
              "code": point.code}
    target = tmp_path / "p.json"
    damaged = [raw[:k] for k in range(len(raw))]
    damaged += [raw[:i] + bytes([raw[i] ^ (1 << bit)]) + raw[i + 1:]
                for i in range(len(raw)) for bit in range(8)]
    reasons = set()
    for data in damaged:  # verify_sealed is read_sealed after the read
        with pytest.raises(IntegrityError) as info:
            verify_sealed(data, target, expect)
        assert info.value.path == target
        reasons.add(info.value.reason.split(" (")[0].split(":")[0])
    assert len(damaged) == 9 * len(raw)
    assert len(reasons) >= 4, reasons  # empty, not JSON, not UTF-8, checksum, ...


def test_rejection_messages_name_the_file_and_the_reason(pristine, tmp_path, caplog,
                                                         monkeypatch):
    root, rows = pristine
    store = tmp_path / "store"
    reasons = {
        b"": "is empty",
        b"\x00\xff\xfe binary": "not UTF-8",
        b'{"key": "abc", "kind"': "not valid JSON",
        b"[1, 2]": "holds a JSON list",
        b'{"key": "x"}\n': "has no checksum",
    }
    for content, reason in reasons.items():
        shutil.rmtree(store, ignore_errors=True)
        shutil.copytree(root, store)
        target = _point_file(store)
        target.write_bytes(content)
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="sandfish.experiments.runner"):
            res = _run(store)
        assert res.computed == 1 and res.rows == rows
        (message,) = [r.getMessage() for r in caplog.records]
        assert str(target) in message and reason in message and "computing it again" in message
    # a value edited by hand: the checksum says so
    shutil.rmtree(store)
    shutil.copytree(root, store)
    target = _point_file(store)
    record = json.loads(target.read_text())
    record["metrics"]["eta"] = 123.0
    target.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    res = _run(store)
    assert "checksum does not match" in res.rejected[0][1]
    # another point's file copied over this one: the key says so
    shutil.copy(_point_file(store, 1), target)
    res = _run(store)
    assert "computed from another key" in res.rejected[0][1]
    # a directory where the point's file belongs: named before any work, not a traceback
    shutil.rmtree(store)
    target.mkdir(parents=True)
    monkeypatch.setattr(runner_module, "evaluate", lambda *a: pytest.fail("work started"))
    with pytest.raises(ValueError, match="is a directory"):
        _run(store)


def test_clean_store_is_reused_bit_for_bit(pristine, tmp_path):
    root, rows = pristine
    before = {p: p.read_bytes() for p in (root / "points").iterdir()}
    res = _run(root)
    assert (res.computed, res.reused, res.rejected) == (0, 2, [])
    assert res.rows == rows
    assert {p: p.read_bytes() for p in (root / "points").iterdir()} == before  # no .lock left


@given(st.recursive(st.none() | st.booleans() | st.integers() | st.text(max_size=5)
                    | st.floats(allow_nan=True, allow_infinity=True),
                    lambda kids: st.lists(kids, max_size=3)
                    | st.dictionaries(st.text(max_size=4), kids, max_size=3), max_leaves=12))
@settings(max_examples=150, deadline=None, database=None)
def test_sealed_records_round_trip_any_json_content(value):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "r.json"
        write_sealed(path, {"value": value})
        got = read_sealed(path, {"value": value})
        assert sealed_text(got) == sealed_text({"value": value})


def test_integrity_helpers_reject_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="length must be an integer in"):
        content_key({}, 0)
    with pytest.raises(ValueError, match="record must be a dict"):
        seal([1])
    with pytest.raises(ValueError, match="must be finite"):  # NaN cannot name a result
        content_key({"x": math.nan})
    with pytest.raises(IntegrityError, match="cannot be read"):
        read_sealed(tmp_path / "missing.json")
    # the point key is the integrity helper's content key of what the point was computed from
    p = POINTS[0]
    assert p.key == content_key({"kind": p.kind, "params": p.params, "seed": p.seed,
                                 "code": p.code}, 16)


# --- two sweeps into one store ---------------------------------------------------------------

_SWEEPER = textwrap.dedent("""
    import json, os, sys, time
    from sandfish.experiments import SerialExecutor, config_from_dict, run_sweep
    from sandfish.experiments import runner
    real = runner.evaluate
    log = sys.argv[3]

    def slow(kind, params, seed):
        with open(log, "a") as fh:  # one line per evaluation, appended atomically
            fh.write(f"{os.getpid()} {params['a_over_lambda']}\\n")
        time.sleep(0.25)
        return real(kind, params, seed)

    runner.evaluate = slow
    spec = json.loads(sys.argv[1])
    while time.time() < float(sys.argv[4]):  # start together
        time.sleep(0.005)
    res = run_sweep(config_from_dict(spec), sys.argv[2], executor=SerialExecutor(),
                    progress=False)
    print(json.dumps({"computed": res.computed, "reused": res.reused, "rows": res.rows}))
""")


def _env():
    return {**os.environ, "PYTHONPATH": str(REPO), "NUMBA_NUM_THREADS": "1"}


def test_two_sweeps_into_one_store_compute_each_point_once(tmp_path):
    spec = {"name": "shared", "base": {"kind": "rft"},
            "grid": {"a_over_lambda": [0.05 * i for i in range(1, 11)]}}
    log = tmp_path / "evaluations.log"
    start = time.time() + 6.0  # both interpreters are up by then (imports take ~4 s)
    procs = [subprocess.Popen([sys.executable, "-c", _SWEEPER, json.dumps(spec),
                               str(tmp_path / "store"), str(log), str(start)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=_env()) for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [err for _, err in outs]
    results = [json.loads(out) for out, _ in outs]
    lines = log.read_text().splitlines()
    values = [line.split()[1] for line in lines]
    assert len(values) == 10 and len(set(values)) == 10  # every point evaluated exactly once
    assert len({line.split()[0] for line in lines}) == 2  # and both sweeps did work
    assert sum(r["computed"] for r in results) == 10
    assert all(r["computed"] + r["reused"] == 10 for r in results)
    assert results[0]["rows"] == results[1]["rows"]
    store = PointStore(tmp_path / "store")
    config = config_from_dict(spec)
    assert all(store.load(p)["key"] == p.key for p in expand(config))  # none corrupted
    assert not list(store.points.glob("*.lock"))


_HOLDER = textwrap.dedent("""
    import sys, time
    from sandfish.locking import FileLock
    lock = FileLock(sys.argv[1])
    assert lock.acquire()
    print("held", flush=True)
    time.sleep(float(sys.argv[2]))
    if len(sys.argv) > 3:  # finish the point as a sweep would, then release
        from sandfish.experiments import PointStore, config_from_dict, expand
        from sandfish.experiments.points import evaluate
        import json
        point = [p for p in expand(config_from_dict(json.loads(sys.argv[3])))
                 if p.key in sys.argv[1]][0]
        result = evaluate(point.kind, point.params, point.seed)
        PointStore(sys.argv[4]).save({"key": point.key, "kind": point.kind,
                                      "params": point.params, "seed": point.seed,
                                      "code": point.code, **result})
    lock.release()
""")


def _hold(lock_path, seconds, *finish):
    proc = subprocess.Popen([sys.executable, "-c", _HOLDER, str(lock_path), str(seconds),
                             *finish], stdout=subprocess.PIPE, text=True, env=_env())
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_locked_point_is_waited_for_and_reused(tmp_path):
    store = PointStore(tmp_path / "store")
    proc = _hold(store.lock(POINTS[0].key).path, 1.0, json.dumps(RFT_SWEEP), str(store.root))
    res = _run(store)
    proc.wait(timeout=30)
    assert (res.computed, res.reused) == (1, 1)  # the other process's point is reused
    assert res.rows == _run(tmp_path / "fresh").rows


def test_lock_of_a_killed_process_is_taken_at_once(tmp_path):
    store = PointStore(tmp_path / "store")
    lock_path = store.lock(POINTS[0].key).path
    proc = _hold(lock_path, 600)
    assert not FileLock(lock_path).acquire()  # held by a live process
    proc.kill()
    proc.wait(timeout=10)
    assert lock_path.exists()  # the killed holder left its file behind
    t0 = time.monotonic()
    res = _run(store)
    assert res.computed == 2 and time.monotonic() - t0 < 10
