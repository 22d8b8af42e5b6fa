"""load_calibration and reference_curves against the tool: a report and a header read
as --calibration reads them, with its errors; `calibrate reference`."""

import io

import numpy as np
import pandas as pd
import pytest

import traction
from conftest import run_cli


def test_report_and_header_give_one_family(tmp_path, soils_path):
    run_cli("--curves", soils_path, "--out", tmp_path / "t.hpp", "--report", tmp_path / "r.json", "-q")
    rep = traction.load_calibration(tmp_path / "r.json")
    hdr = traction.load_calibration(str(tmp_path / "t.hpp"))
    ran = traction.calibrate(soils_path)
    assert rep.subparameters == hdr.subparameters == ran.subparameters
    # The default, --model auto, picks the linear model on Brixius's curves.
    assert (rep.n, rep.s1, rep.model, rep.method) == (25, ran.s1, "two_exponential_linear", "joint")
    assert rep.input_sha256 == hdr.input_sha256 == ran.input_sha256
    assert [c["label"] for c in rep.curves] == [c["label"] for c in ran.curves]
    assert hdr.curves == []
    _, out, _ = run_cli("eval", "--calibration", tmp_path / "r.json", "--k", "12", "--slip", "0.5")
    assert out.strip().splitlines()[-1].startswith("0.5,")
    with pytest.raises(traction.Error, match="no header of its own"):
        rep.header()


def test_bad_files_have_the_tools_messages(tmp_path):
    bad = tmp_path / "bad.hpp"
    bad.write_text("#pragma once\nnamespace traction::generated {\ninline constexpr int kSchemaVersion = 1;\n}\n")
    with pytest.raises(traction.Error) as e:
        traction.load_calibration(bad)
    code, _, err = run_cli("setpoint", "--slip", "0.1", "--kappa", "0.3", "--rho-e", "0.05", "--calibration", bad,
                           check=False)
    assert code == 1 and err == f"calibrate: error: {e.value}\n"
    assert "bad.hpp:" in str(e.value)
    with pytest.raises(traction.Error):
        traction.load_calibration(tmp_path / "missing.json")


def test_reference_curves_equal_the_tool():
    _, out, _ = run_cli("reference", "--bn", "7,12.5,40", "--points", "9")
    want = pd.read_csv(io.StringIO(out), comment="#", float_precision="round_trip")
    got = traction.reference_curves(bn=[7, 12.5, 40], points=9)
    assert list(got.columns) == ["curve", "slip", "kappa_prime"]
    assert got["curve"].tolist() == want["curve"].tolist()
    np.testing.assert_array_equal(got["slip"].to_numpy(), want["slip"].to_numpy())
    np.testing.assert_array_equal(got["kappa_prime"].to_numpy(), want["kappa_prime"].to_numpy())
    # The tool's parser refuses what the library refuses, in its own words.
    code, _, err = run_cli("reference", "--bn", "-3", check=False)
    with pytest.raises(traction.Error, match="mobility number must be positive, got -3"):
        traction.reference_curves(bn=[-3])
    assert code == 2 and "mobility number -3" in err


def test_help_shows_docstrings():
    assert "calibrate --curves" in traction.calibrate.__doc__
    assert "--calibration" in traction.load_calibration.__doc__
    assert traction.Calibration.setpoint.__doc__ and "broadcast" in traction.Calibration.setpoint.__doc__
