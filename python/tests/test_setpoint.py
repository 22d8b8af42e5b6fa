"""Calibration.lookup and .setpoint against `calibrate setpoint` (the same numbers and
statuses), numpy broadcasting, float32, bad arrays, and the GIL released in the loop."""

import json
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import traction
from conftest import run_cli


@pytest.fixture(scope="module")
def report(tmp_path_factory, soils_path):
    path = tmp_path_factory.mktemp("cal") / "report.json"
    run_cli("--curves", soils_path, "--out", path.with_suffix(".hpp"), "--report", path, "-q")
    return path


@pytest.fixture(scope="module")
def cal(report):
    return traction.load_calibration(report)


# Operating points of every kind: inside the family, below and above it, at small slip,
# out of range, not finite; tunings the runtime refuses.
POINTS = [
    (0.12, 0.30, 0.05, 0.04, 0.25), (0.08, 0.22, 0.07, 0.04, 0.0), (0.2, 0.45, 0.03, 0.05, 1.0),
    (0.15, 0.05, 0.05, 0.04, 0.25), (0.15, 0.95, 0.05, 0.04, 0.25), (0.001, 0.01, 0.05, 0.04, 0.25),
    (1.5, 0.3, 0.05, 0.04, 0.25), (float("nan"), 0.3, 0.05, 0.04, 0.25), (0.12, float("inf"), 0.05, 0.04, 0.25),
    (0.12, 0.30, 0.05, 0.04, 1.5), (0.12, 0.30, 0.05, -0.2, 0.25), (0.3, 0.5, 0.1, 0.02, 0.5),
]


def test_setpoint_equals_cli(cal, report):
    cols = [np.array(c) for c in zip(*POINTS)]
    got = cal.setpoint(*cols)
    for i, (s, k, re, ri, sg) in enumerate(POINTS):
        code, out, _ = run_cli("setpoint", "--slip", repr(s), "--kappa", repr(k), "--rho-e", repr(re), "--rho-i", repr(ri),
                            "--sigma", repr(sg), "--calibration", report, "-q", check=False)
        if code == 2:  # the tool's parser refuses what the runtime answers with a status
            finite = all(np.isfinite([s, k, re, ri, sg]))
            assert got["status"][i] == ("out_of_range" if finite else "not_finite"), (i, got["status"][i])
            assert not got["upd_con"][i] and np.isnan(got["setpoint"][i])
            continue
        want = json.loads(out)
        assert got["status"][i] == want["status"] and got["reason"][i] == want["reason"], i
        assert bool(got["upd_con"][i]) == bool(want["upd_con"])
        for key in ("index", "setpoint", "s0", "kappa_at_setpoint", "eta_t_at_setpoint"):
            if want[key] is None:
                assert np.isnan(got[key][i]), (i, key)
            else:
                assert got[key][i] == want[key], (i, key)  # bit-identical
        if want["params"] is not None:
            assert list(got["params"][i]) == [want["params"][n] for n in ("a0", "c0", "b0", "c1", "b1", "d")]
    assert set(got["status"]) >= {"ok", "below_family", "above_family", "not_finite", "out_of_range"}


def test_lookup_equals_setpoints_lookup(cal):
    s = np.linspace(0.02, 0.4, 30)
    k = np.linspace(0.1, 0.6, 30)
    a = cal.lookup(s, k, 0.05)
    b = cal.setpoint(s, k, 0.05)
    np.testing.assert_array_equal(a["index"], b["index"])
    np.testing.assert_array_equal(a["params"], b["params"])
    assert "setpoint" not in a


def test_broadcasting_equals_elementwise(cal):
    s = np.array([[0.05], [0.12], [0.25]])
    k = np.array([0.2, 0.3, 0.4, 0.5])
    got = cal.setpoint(s, k, 0.05, rho_i=np.array([0.03, 0.04, 0.05, 0.06]), sigma=0.5)
    assert got["setpoint"].shape == (3, 4) and got["params"].shape == (3, 4, 6)
    for i in range(3):
        for j in range(4):
            one = cal.setpoint(s[i, 0], k[j], 0.05, rho_i=[0.03, 0.04, 0.05, 0.06][j], sigma=0.5)
            assert one["setpoint"].shape == ()
            assert one["status"].shape == () and one["status"] == got["status"][i, j]
            np.testing.assert_array_equal(one["setpoint"], got["setpoint"][i, j])


def test_float32_runs_the_float_runtime(cal):
    s = np.linspace(0.03, 0.35, 200)
    k = np.linspace(0.15, 0.6, 200)
    d = cal.setpoint(s, k, 0.05)
    f = cal.setpoint(s.astype(np.float32), k.astype(np.float32), np.float32(0.05))
    assert f["setpoint"].dtype == np.float32 and d["setpoint"].dtype == np.float64
    both = (d["status"] == "ok") & (f["status"] == "ok")
    assert both.sum() > 150
    # The float search stops within 1e-3 of the optimum (runtime/setpoint.hpp).
    assert np.max(np.abs(f["setpoint"][both] - d["setpoint"][both])) < 2e-3
    assert not np.array_equal(f["setpoint"][both].astype(np.float64), d["setpoint"][both])
    mixed = cal.setpoint(s.astype(np.float32), k, 0.05)  # float32 with float64: float64
    assert mixed["setpoint"].dtype == np.float64


def test_bad_arrays(cal):
    with pytest.raises(traction.Error, match=r"do not broadcast.*slip \(3,\), kappa \(4,\)"):
        cal.setpoint(np.zeros(3), np.zeros(4), 0.05)
    with pytest.raises(traction.Error, match="kappa: dtype complex128"):
        cal.setpoint(0.1, np.array([0.3 + 1j]), 0.05)
    with pytest.raises(traction.Error, match="rho_e: dtype <U"):
        cal.lookup(0.1, 0.3, np.array(["0.05"]))
    with pytest.raises(traction.Error, match="lookup 'fast'"):
        cal.lookup(0.1, 0.3, 0.05, method="fast")
    base = np.linspace(0.02, 0.3, 40)
    view = np.stack([base, base], axis=1)[:, 0]
    assert not view.flags["C_CONTIGUOUS"]
    np.testing.assert_array_equal(cal.setpoint(view, 0.3, 0.05)["setpoint"], cal.setpoint(base, 0.3, 0.05)["setpoint"])
    ints = cal.setpoint(np.array([0, 1]), np.array([0, 0]), 0)
    assert ints["setpoint"].dtype == np.float64 and list(ints["status"]) == ["slip_too_small", "out_of_range"]


def test_the_gil_is_released_in_the_loop(cal):
    n = 400_000
    s = np.full(n, 0.12)
    k = np.full(n, 0.30)

    def longest_pause(stop):
        """The longest time this thread could not run while `stop` was false."""
        last, pause = time.perf_counter(), 0.0
        while not stop():
            now = time.perf_counter()
            pause, last = max(pause, now - last), now
        return pause

    done = threading.Event()
    worker = threading.Thread(target=lambda: (cal.setpoint(s, k, 0.05), done.set()))
    t1 = time.perf_counter()
    worker.start()
    pause = longest_pause(done.is_set)
    took = time.perf_counter() - t1
    worker.join()
    # A call that held the GIL would stop this thread for the whole loop, most of the
    # call; released, this thread runs beside it, paused only by the scheduler.
    assert pause < 0.25 * took, (pause, took)
    # A pool of set-point calls runs them concurrently (overlapping in time) and gives
    # the serial answers.
    spans = []

    def call(i):
        start = time.perf_counter()
        r = cal.setpoint(s[: n // 2] + 0.001 * i, k[: n // 2], 0.05)["setpoint"]
        spans.append((start, time.perf_counter()))
        return r

    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(call, range(2)))
    for i in range(2):
        np.testing.assert_array_equal(results[i], cal.setpoint(s[: n // 2] + 0.001 * i, k[: n // 2], 0.05)["setpoint"])
    (a0, a1), (b0, b1) = spans
    assert a0 < b1 and b0 < a1
