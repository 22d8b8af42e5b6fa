"""Shared helpers: the `calibrate` executable of this build (TRACTION_CALIBRATE) and the
source tree (TRACTION_SOURCE_DIR), set by CTest (python/CMakeLists.txt)."""

import json
import os
import subprocess

import numpy as np
import pytest

CALIBRATE = os.environ.get("TRACTION_CALIBRATE", "calibrate")
SOURCE_DIR = os.environ.get("TRACTION_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


def run_cli(*args, cwd=None, check=True):
    """`calibrate ARGS`: (exit code, stdout, stderr)."""
    p = subprocess.run([CALIBRATE, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"calibrate {' '.join(map(str, args))} exited {p.returncode}: {p.stderr}")
    return p.returncode, p.stdout, p.stderr


def without_provenance(report):
    """A report without the key that names the command of the run (the tool's
    command line, or traction.calibrate)."""
    report = json.loads(json.dumps(report))
    report.pop("provenance", None)
    return report


def noisy_corpus(seed):
    """Drawbar-test-like curves the code under test did not make: two source models
    (a saturating exponential with a second slow term, and a tanh law with a falling
    linear part), irregular slips, noise, rounding to 3 decimals, rows shuffled."""
    rng = np.random.default_rng(seed)
    rows = []
    for j, (a, b, c) in enumerate([(0.42, 9.0, 0.05), (0.50, 11.0, 0.08), (0.58, 13.0, 0.10), (0.66, 15.0, 0.12),
                                   (0.74, 17.0, 0.15)]):
        slips = np.sort(np.round(rng.uniform(0.01, 0.6, 14), 3))
        slips = np.unique(np.concatenate([[0.0], slips]))
        if j % 2 == 0:
            kp = a - a * np.exp(-b * slips) - c * np.exp(-1.5 * slips) + c
        else:
            kp = (a + 0.02) * np.tanh(0.8 * b * slips) - 0.05 * slips
        kp = np.round(kp + rng.normal(0.0, 0.004, slips.size), 3)
        for s, k in zip(slips, kp):
            rows.append((f"soil {j + 1}", float(s), float(k), float(np.round(rng.uniform(0.5, 2.0), 2))))
    order = rng.permutation(len(rows))
    return [rows[i] for i in order]


@pytest.fixture(scope="module")
def soils_path():
    return os.path.join(SOURCE_DIR, "data", "soils.csv")
