"""traction.calibrate against `calibrate --curves` on the same data: the same header
bytes and the same report (but the command that made it), for a file, a DataFrame and a
mapping of arrays; the fitting controls; refusals; write_header's transaction."""

import io
import json
import os

import numpy as np
import pandas as pd
import pytest

import traction
from conftest import noisy_corpus, run_cli, without_provenance


def cli_calibration(tmp_path, text, name, *options):
    """`calibrate --curves NAME` of `text` (or, text None, of the file NAME as given)."""
    if text is not None:
        (tmp_path / name).write_text(text)
    code, _, err = run_cli("--curves", name, "--out", "cli.hpp", "--report", "cli.json", "-q", *options,
                           cwd=tmp_path, check=False)
    report = json.loads((tmp_path / "cli.json").read_text())
    header = (tmp_path / "cli.hpp").read_bytes() if code == 0 else None
    return code, header, report, err


def test_version_is_the_tools():
    _, out, _ = run_cli("--version")
    assert traction.__version__ in out
    assert isinstance(traction.__version__, str) and traction.__version__.count(".") == 2


def test_file_input_equals_cli(tmp_path, soils_path):
    cal = traction.calibrate(soils_path)
    code, header, report, _ = cli_calibration(tmp_path, None, soils_path)
    assert code == 0 and cal.ok
    assert cal.header().encode() == header
    assert without_provenance(cal.report) == without_provenance(report)


def test_dataframe_of_a_noisy_corpus_equals_cli(tmp_path):
    rows = noisy_corpus(3)
    df = pd.DataFrame(rows, columns=["curve", "slip", "kappa_prime", "weight"])
    cal = traction.calibrate(df, name="drawbar.csv")
    code, header, report, _ = cli_calibration(tmp_path, cal.input_csv, "drawbar.csv")
    assert code == 0 and cal.ok
    assert cal.header().encode() == header
    assert without_provenance(cal.report) == without_provenance(report)
    # The arrays reach the reader exactly (shortest round-trip numbers).
    back = pd.read_csv(io.StringIO(cal.input_csv), float_precision="round_trip")
    for label, g in df.groupby("curve", sort=False):
        b = back[back["curve"] == label]
        np.testing.assert_array_equal(b["slip"].to_numpy(), g["slip"].to_numpy())
        np.testing.assert_array_equal(b["kappa_prime"].to_numpy(), g["kappa_prime"].to_numpy())
        np.testing.assert_array_equal(b["weight"].to_numpy(), g["weight"].to_numpy())
    # The weights were used: the unweighted fit differs.
    plain = traction.calibrate(df.drop(columns="weight"), name="drawbar.csv")
    assert plain.subparameters != cal.subparameters


def test_reference_dataframe_is_the_shipped_file(soils_path):
    cal = traction.calibrate(traction.reference_curves(), name="soils.csv")
    shipped = "".join(l for l in open(soils_path) if not l.startswith("#"))
    assert cal.input_csv == shipped


def test_mapping_equals_dataframe_and_cli(tmp_path):
    rows = noisy_corpus(5)
    df = pd.DataFrame(rows, columns=["curve", "slip", "kappa_prime", "weight"]).drop(columns="weight")
    mapping = {label: (g["slip"].to_numpy(), g["kappa_prime"].to_numpy()) for label, g in df.groupby("curve", sort=False)}
    a = traction.calibrate(df)
    b = traction.calibrate(mapping)
    assert a.header() == b.header()
    code, header, _, _ = cli_calibration(tmp_path, b.input_csv, "curves.csv")
    assert code == 0 and b.header().encode() == header


def test_fitting_controls_equal_the_options(tmp_path, soils_path):
    cal = traction.calibrate(soils_path, method="paper", model="two_exponential_linear",
                             bounds={"b0": (0, 50), "a0": (0, None)}, starts=2, seed=11, start={"b0": 8})
    code, header, report, _ = cli_calibration(tmp_path, None, soils_path, "--method", "paper", "--model",
                                              "two_exponential_linear", "--bounds", "b0=0.0:50.0,a0=0.0:inf",
                                              "--starts", "2", "--seed", "11", "--start", "b0=8.0")
    assert code == 0 and cal.header().encode() == header
    assert without_provenance(cal.report) == without_provenance(report)
    fixed = traction.calibrate(soils_path, fix={"c1": 0, "b1": 0})
    code, header, _, _ = cli_calibration(tmp_path, None, soils_path, "--fix", "c1=0,b1=0")
    assert code == 0 and fixed.header().encode() == header
    assert fixed.subparameters["c1"] == [0.0, 0.0, 0.0]


def test_bad_controls_have_the_tools_messages(tmp_path, soils_path):
    paper = ["--model", "two_exponential"]
    for kwargs, option in [({"fix": {"d": 0}, "model": "two_exponential"}, ["--fix", "d=0.0"] + paper),
                           ({"fix": {"q": 1}}, ["--fix", "q=1.0"]),
                           ({"bounds": {"b0": (5, 1)}}, ["--bounds", "b0=5.0:1.0"])]:
        with pytest.raises(traction.Error) as e:
            traction.calibrate(soils_path, **kwargs)
        code, _, err = run_cli("--curves", soils_path, "--out", tmp_path / "x.hpp", *option, check=False)
        assert code == 2
        assert f"calibrate: error: {e.value}\n" in err
    with pytest.raises(traction.Error, match="method 'fast'"):
        traction.calibrate(soils_path, method="fast")


def test_refused_run_and_write_header_transaction(tmp_path):
    base = traction.reference_curves(bn=[10, 20, 40], points=12)
    twin = base[base["curve"] == "Bn=20"].assign(curve="copy")
    cal = traction.calibrate(pd.concat([base, twin]), name="twins.csv")
    code, _, report, err = cli_calibration(tmp_path, cal.input_csv, "twins.csv")
    assert code == 1 and not cal.ok
    assert f"calibrate: error: {cal.refusal}\n" in err
    assert without_provenance(cal.report) == without_provenance(report) and report["ok"] is False
    target = tmp_path / "params.hpp"
    target.write_text("mine\n")
    with pytest.raises(traction.Error, match="refused"):
        cal.write_header(target)
    assert target.read_text() == "mine\n"
    good = traction.calibrate(base)
    assert good.write_header(target) is False
    assert target.read_text() == good.header()
    assert good.write_header(target) is True  # unchanged
    with pytest.raises(traction.Error):
        good.write_header(tmp_path)  # a directory is no output
    assert sorted(os.listdir(tmp_path)) == sorted(["params.hpp", "twins.csv", "cli.json"])


def test_c_header_equals_cli(tmp_path, soils_path):
    cal = traction.calibrate(soils_path)
    run_cli("--curves", soils_path, "--out", tmp_path / "t.h", "--language", "c", "-q")
    assert cal.header("c").encode() == (tmp_path / "t.h").read_bytes()
    with pytest.raises(traction.Error, match="language 'rust'"):
        cal.header("rust")


def test_bad_arrays_are_refused_with_array_and_index():
    good = {f"c{j}": (np.linspace(0, 0.6, 10), (0.3 + 0.1 * j) * (1 - np.exp(-10 * np.linspace(0, 0.6, 10))))
            for j in range(3)}
    cases = []
    nan = dict(good)
    nan["c1"] = (good["c1"][0], np.where(np.arange(10) == 4, np.nan, good["c1"][1]))
    cases.append((nan, r"curves\['c1'\]\[4\]: kappa_prime is nan"))
    inf = dict(good)
    inf["c2"] = (np.where(np.arange(10) == 7, np.inf, good["c2"][0]), good["c2"][1])
    cases.append((inf, r"curves\['c2'\]\[7\]: slip is inf"))
    short = dict(good)
    short["c0"] = (good["c0"][0], good["c0"][1][:9])
    cases.append((short, r"curves\['c0'\]: slip has 10 values, kappa_prime 9"))
    text = dict(good)
    text["c0"] = (good["c0"][0].astype(str), good["c0"][1])
    cases.append((text, r"curves\['c0'\] slip: dtype <U.* is not an array of real numbers"))
    cplx = dict(good)
    cplx["c0"] = (good["c0"][0] + 0j, good["c0"][1])
    cases.append((cplx, r"dtype complex128"))
    flat = dict(good)
    flat["c0"] = (good["c0"][0].reshape(2, 5), good["c0"][1])
    cases.append((flat, r"one-dimensional"))
    percent = dict(good)
    percent["c1"] = (good["c1"][0] * 100, good["c1"][1])
    cases.append((percent, r"curves\['c1'\]\[1\]: slip 6.66.* is outside \[0, 1\]: it looks like percent"))
    repeat = dict(good)
    repeat["c2"] = (np.where(np.arange(10) == 3, good["c2"][0][2], good["c2"][0]), good["c2"][1])
    cases.append((repeat, r"curves\['c2'\]\[3\]: curve 'c2' repeats slip"))
    for curves, message in cases:
        with pytest.raises(traction.Error, match=message):
            traction.calibrate(curves)
    with pytest.raises(ValueError):  # traction.Error is a ValueError
        traction.calibrate(nan)


def test_non_contiguous_and_integer_arrays_are_read_as_values():
    wide = traction.reference_curves(bn=[10, 20, 40], points=20)
    curves = {}
    strided = {}
    for label, g in wide.groupby("curve", sort=False):
        s, k = g["slip"].to_numpy(), g["kappa_prime"].to_numpy()
        big = np.zeros((s.size, 2))
        big[:, 0] = s
        strided[label] = (big[:, 0], k[::-1][::-1])
        curves[label] = (s.copy(), k.copy())
    assert not strided["Bn=10"][0].flags["C_CONTIGUOUS"]
    assert traction.calibrate(strided).header() == traction.calibrate(curves).header()


def test_dataframe_rows_in_messages_and_columns():
    df = traction.reference_curves(bn=[10, 20, 40], points=12)
    bad = df.copy()
    bad.loc[17, "slip"] = np.nan
    with pytest.raises(traction.Error, match=r"row 17 \(curve 'Bn=20'\): slip is nan"):
        traction.calibrate(bad)
    with pytest.raises(traction.Error, match="missing column"):
        traction.calibrate(df.rename(columns={"slip": "s"}))
    with pytest.raises(traction.Error, match="unknown column"):
        traction.calibrate(df.assign(extra=1.0))
