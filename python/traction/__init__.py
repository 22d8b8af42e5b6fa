"""traction: the optimal traction control toolchain from Python.

The same C++ libraries as the ``calibrate`` tool, so every number is the tool's:

    import traction
    cal = traction.calibrate(df)            # DataFrame curve, slip, kappa_prime[, weight]
    cal.write_header("traction_params.hpp") # the bytes `calibrate --curves` writes
    sp = cal.setpoint(slip, kappa, rho_e)   # numpy arrays, broadcast; GIL released

Errors are ``traction.Error`` (a ``ValueError``) with the tool's messages, naming the
array and index (or the DataFrame row) where arrays were given.
"""

import os as _os

import numpy as _np

from ._traction import Calibration, Error, __version__, builtin_calibration, git_describe  # noqa: F401
from . import _traction

__all__ = ["Calibration", "Error", "builtin_calibration", "calibrate", "default_scenario", "fit_field", "load_calibration",
           "reference_curves", "simulate", "estimate", "__version__"]


_STATUS = _np.asarray(_traction._status_names, dtype=object)
_REASON = _np.asarray(_traction._status_reasons, dtype=object)


class Points(dict):
    """The answers of Calibration.lookup and .setpoint: arrays by key. "status" and
    "reason" (the runtime's status names and messages, object arrays) are made from
    "status_code" when first read: text for a million points costs more than the
    look-ups."""

    def __missing__(self, key):
        if key in ("status", "reason"):
            table = _STATUS if key == "status" else _REASON
            codes = self["status_code"]
            value = table[codes.ravel()].reshape(codes.shape)
            self[key] = value
            return value
        raise KeyError(key)


def _points(method):
    def call(self, *args, **kwargs):
        return Points(method(self, *args, **kwargs))

    call.__name__, call.__doc__ = method.__name__, method.__doc__
    return call


Calibration.lookup = _points(Calibration.lookup)
Calibration.setpoint = _points(Calibration.setpoint)


def _items(name, params):
    """'NAME=VALUE,...' of a mapping, as the tool's --fix/--start take it."""
    if params is None:
        return ""
    if isinstance(params, str):
        return params
    return ",".join(f"{k}={float(v)!r}" for k, v in params.items())


def _bounds(bounds):
    if bounds is None:
        return ""
    if isinstance(bounds, str):
        return bounds
    return ",".join(f"{k}={float(lo)!r}:{'inf' if hi is None or _np.isposinf(hi) else repr(float(hi))}"
                    for k, (lo, hi) in bounds.items())


def _curve_items(curves):
    """(label, slip, kappa_prime, weight or None, DataFrame rows or None) per curve, in
    order of first appearance."""
    if hasattr(curves, "groupby") and hasattr(curves, "columns"):  # a pandas DataFrame
        missing = [c for c in ("curve", "slip", "kappa_prime") if c not in curves.columns]
        if missing:
            raise Error(f"DataFrame: missing column(s) {', '.join(missing)}; expected curve, slip, kappa_prime[, weight]")
        extra = [c for c in curves.columns if c not in ("curve", "slip", "kappa_prime", "weight")]
        if extra:
            raise Error(f"DataFrame: unknown column(s) {', '.join(map(str, extra))}; expected curve, slip, kappa_prime[, weight]")
        labels = curves["curve"].to_numpy()
        positions = _np.arange(len(curves), dtype=_np.int64)
        out = []
        seen = {}
        for i, label in enumerate(labels):
            if not isinstance(label, str):
                raise Error(f"row {i}: curve label {label!r} is not a string")
            seen.setdefault(label, []).append(i)
        for label, rows in seen.items():
            rows = _np.asarray(rows, dtype=_np.int64)
            w = curves["weight"].to_numpy()[rows] if "weight" in curves.columns else None
            out.append((label, curves["slip"].to_numpy()[rows], curves["kappa_prime"].to_numpy()[rows], w,
                        positions[rows].tolist()))
        return out
    out = []
    for label, value in curves.items():
        if not isinstance(label, str):
            raise Error(f"curves: label {label!r} is not a string")
        value = tuple(value)
        if len(value) not in (2, 3):
            raise Error(f"curves['{label}']: expected (slip, kappa_prime) or (slip, kappa_prime, weight)")
        out.append((label, value[0], value[1], value[2] if len(value) == 3 else None, None))
    return out


def calibrate(curves, *, method="joint", model=_traction.default_model, fix=None, bounds=None, starts=0,
              seed=_traction.default_seed, start=None, max_iterations=_traction.default_max_iterations,
              name="curves.csv"):
    """Calibrate reference curves into a family, as ``calibrate --curves`` does.

    curves: a mapping label -> (slip, kappa_prime[, weight]) of arrays, a pandas
        DataFrame with columns curve, slip, kappa_prime[, weight], or the path of a
        curves file (read exactly as the tool reads it).
    method: "joint" or "paper"; model: "auto" (the default: both models, the one of
        least AICc kept), "two_exponential" (the paper's) or "two_exponential_linear"; fix: {"c1": 0, "b1": 0}; bounds: {"b0": (0, 100)} (upper None or inf:
        unbounded); starts, seed: random starts per curve fit; start: {"b0": 8} for
        every curve or a list of the tool's --start texts ("Bn=7:b0=9");
        max_iterations: per Levenberg-Marquardt solve.
    name: the input's file name the header records (arrays and DataFrames only): the
        header equals ``calibrate --curves NAME`` of a file holding ``input_csv``.

    Returns a Calibration; a refused run has ok False and the reason in refusal (its
    report still says every family tried). Raises Error on bad input.
    """
    starts_list = [] if start is None else ([start] if isinstance(start, str) else
                                            list(start) if isinstance(start, (list, tuple)) else [_items("start", start)])
    req = _traction._request(method, model, _items("fix", fix), _bounds(bounds), int(starts), int(seed),
                             starts_list, int(max_iterations))
    if isinstance(curves, (str, _os.PathLike)):
        return _traction._calibrate_file(_os.fspath(curves), req)
    return _traction._calibrate_arrays(_curve_items(curves), name, req)


def load_calibration(path):
    """A report of ``calibrate --report`` or a generated header, read as
    ``--calibration`` reads it; raises Error naming the file and line."""
    return _traction.load_calibration(_os.fspath(path))


def reference_curves(bn=(7, 10, 15, 20, 30, 45, 80), points=50):
    """Brixius (1987) reference curves as ``calibrate reference --bn ... --points N``
    writes them: a pandas DataFrame (curve, slip, kappa_prime) when pandas is installed,
    else a dict label -> (slip, kappa_prime)."""
    import csv
    import io
    text = _traction._reference_csv([float(b) for b in bn], int(points))
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].startswith("#")][1:]
    try:
        import pandas as pd
    except ImportError:
        out = {}
        for label, s, k in rows:
            out.setdefault(label, ([], []))
            out[label][0].append(float(s))
            out[label][1].append(float(k))
        return {k: (_np.asarray(s), _np.asarray(v)) for k, (s, v) in out.items()}
    return pd.DataFrame({"curve": [r[0] for r in rows], "slip": [float(r[1]) for r in rows],
                         "kappa_prime": [float(r[2]) for r in rows]})


def fit_field(slip, kappa, *, weight=None, mode="free", calibration=None, loss=None, loss_scale=0.01,
              sigma=(0.0, 0.25, 0.5, 0.75, 1.0), rho_i=0.04):
    """Fit measured operating points (slip, biased kappa) with the two-exponential
    curve, as ``calibrate field --data POINTS`` does: mode "free" (c0, b0, c1, b1,
    rho_e) or "family" (k, rho_e in `calibration`, default the built-in table); loss
    None, "huber" or "cauchy" with loss_scale. Returns a dict with params, rho_e,
    std_error, covariance, correlation, warnings, rmse, nrmse and the set-points of the
    fitted curve for each sigma (up to the family's s1). Raises Error on bad arrays
    (naming the array and index) and on a fit that fails or is no traction curve."""
    return _traction._fit_field(slip, kappa, weight, mode, calibration, "none" if loss is None else loss,
                                float(loss_scale), [float(s) for s in sigma], float(rho_i))


def default_scenario():
    """The built-in scenario of ``calibrate simulate`` (the 6.5 t tractor) as a dict.

    A scenario with ``"base": "paper"`` is merged over the paper's study instead."""
    import json
    return json.loads(_traction._default_scenario())


def simulate(scenario=None, *, calibration=None, trace="dataframe"):
    """The closed-loop simulation of ``calibrate simulate``: scenario a dict (keys as in
    ``calibrate simulate --print-scenario``) or None for the built-in one; calibration
    the firmware's table (default the built-in one). Returns (summary dict as
    summary.json, trace as a pandas DataFrame, or a dict of arrays with
    trace="arrays")."""
    import io
    import json
    text = "" if scenario is None else json.dumps(scenario)
    summary, csv = _traction._simulate(text, calibration)
    lines = [l for l in csv.splitlines() if not l.startswith("#")]
    if trace == "dataframe":
        import pandas as pd
        return json.loads(summary), pd.read_csv(io.StringIO("\n".join(lines)), float_precision="round_trip")
    data = _np.genfromtxt(io.StringIO("\n".join(lines)), delimiter=",", names=True, dtype=None, encoding="utf-8")
    return json.loads(summary), {n: _np.asarray(data[n]) for n in data.dtype.names}


def estimate(log, vehicle, *, rho_i=0.04, point_interval=0.1, **fit):
    """The traction curve of a logged run, as ``calibrate field --data LOG --vehicle V``:
    `log` a DataFrame with the log's columns (time, torque_rl, ..., omega_rl, ...,
    speed, load_fl, load_fr, draft[, draft_vertical, accel_z, pitch]; units in the
    names as in a log file), `vehicle` a dict of the vehicle file's keys. The
    estimator runs over the samples, one point is kept per `point_interval` seconds and
    the points are fitted by fit_field (keywords `fit` passed on: mode, calibration,
    loss, loss_scale, sigma). Returns fit_field's dict with "points" (slip, kappa
    arrays) and "data" (rows, sample time, gaps, skipped samples). Errors name
    "log row N" (the DataFrame's position) or "vehicle"."""
    import json
    import re
    import tempfile
    with tempfile.TemporaryDirectory(prefix="traction-") as tmp:
        log_path = _os.path.join(tmp, "log.csv")
        vehicle_path = _os.path.join(tmp, "vehicle.json")
        # Created exclusively in a private directory, read by the tool's readers.
        with open(log_path, "x", encoding="utf-8") as f:
            log.to_csv(f, index=False, float_format="%.17g")
        with open(vehicle_path, "x", encoding="utf-8") as f:
            json.dump(vehicle, f)
        try:
            slip, kappa, info = _traction._estimate_points(log_path, vehicle_path, float(rho_i), float(point_interval))
        except Error as e:
            text = re.sub(re.escape(log_path) + r":(\d+):", lambda m: "log header:" if m.group(1) == "1" else f"log row {int(m.group(1)) - 2}:", str(e))
            raise Error(text.replace(log_path, "log").replace(vehicle_path, "vehicle")) from None
    result = fit_field(slip, kappa, rho_i=rho_i, **fit)
    result["points"] = {"slip": slip, "kappa": kappa}
    result["data"] = info
    return result
