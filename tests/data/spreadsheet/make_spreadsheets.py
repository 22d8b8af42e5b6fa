#!/usr/bin/env python3
"""Writes the spreadsheet dialects of tests/spreadsheet.tests.cmake (deterministic; run
from this folder). Each holds the data of a documented file in another form, so that a
run on it must give what the run on the documented file gives:

from data/soils.csv (the seven Brixius curves):
  curves_semicolon.csv  ';', decimal comma, CRLF, `Curve;Slip [%];Kappa_Prime [-]`
  curves_tab.csv        tabs, `curve<TAB>slip (-)<TAB>kappa_prime`
  curves_excel.csv      Excel's trailing empty cells, an empty row ',,,,' and a blank line
  curves_renamed.csv    `Soil,Slip,K`, slip in percent without a unit in the header
  curves_two_slips.csv  a header with `slip` and `Slip [%]`
  curves_bad_unit.csv   `slip [mm]`
from tests/data/field/log.csv and points.csv:
  log_semicolon.csv     ';', decimal comma, units (ms, kN m, rpm, km/h, kN), an extra
                        engine_rpm column, trailing ';'
  log_rpm.csv           wheel speeds in rpm, header without units (first 400 rows)
  log_kmh.csv           speed in km/h, header without units (first 400 rows)
  log_ms.csv            time in ms, header without units (first 50 rows)
  points_semicolon.csv  ';', decimal comma, `Slip [%];Kappa`

A value in another unit is the fraction's (or SI value's) double times the unit's factor,
so that reading it back gives the value within an ulp or two: the summaries printed agree.
"""
import csv
import math

ROOT = "../../.."


def percent(text):
    return repr(float(text) * 100)


def comma(text):
    return text.replace(".", ",")


def data_rows(path):
    with open(path, newline="") as f:
        return [r for r in csv.reader(f) if r and not r[0].startswith("#")]


def write(path, lines, newline="\n"):
    with open(path, "w", newline="") as f:
        f.write(newline.join(lines) + newline)


curves = data_rows(f"{ROOT}/data/soils.csv")[1:]
write("curves_semicolon.csv",
      ["Curve;Slip [%];Kappa_Prime [-]"] +
      [";".join([c, comma(percent(s)), comma(k)]) for c, s, k in curves], "\r\n")
write("curves_tab.csv", ["curve\tslip (-)\tkappa_prime"] + ["\t".join(r) for r in curves])
excel = ["curve,slip,kappa_prime,,"] + [",".join(r) + ",," for r in curves]
excel.insert(60, ",,,,")
excel.insert(120, "")
write("curves_excel.csv", excel)
write("curves_renamed.csv",
      ["Soil,Slip,K"] + [",".join([c, percent(s), k]) for c, s, k in curves])
write("curves_two_slips.csv", ["curve,slip,Slip [%],kappa_prime"] +
      [",".join([c, s, s, k]) for c, s, k in curves[:20]])
write("curves_bad_unit.csv", ["curve,slip [mm],kappa_prime"] + [",".join(r) for r in curves[:20]])

with open(f"{ROOT}/tests/data/field/log.csv", newline="") as f:
    log_lines = f.read().splitlines()
comments = [l for l in log_lines if l.startswith("#")]
rows = [l.split(",") for l in log_lines if l and not l.startswith("#")]
header, samples = rows[0], rows[1:]
col = {n: i for i, n in enumerate(header)}
units = {"time": ("ms", 1000), "torque": ("kN m", 1e-3), "omega": ("rpm", 30 / math.pi),
         "speed": ("km/h", 3.6), "load": ("kN", 1e-3), "draft": ("kN", 1e-3)}


def kind(name):
    return name.split("_")[0]


def convert(name, cell, table):
    if cell in ("", "nan", "NA"):
        return cell
    unit = table.get(kind(name))
    return "%.12g" % (float(cell) * unit[1]) if unit else cell


def with_units(name):
    unit = units.get(kind(name))
    return f"{name.capitalize()} [{unit[0]}]" if unit else name


out = [";".join([with_units(n) for n in header] + ["engine_rpm"]) + ";"]
for r in samples:
    cells = [comma(convert(n, c, units)) for n, c in zip(header, r)] + ["1850"]
    out.append(";".join(cells) + ";")
write("log_semicolon.csv", out)


def plain_log(path, kinds, n):
    table = {k: units[k] for k in kinds}
    write(path, [",".join(header)] + [",".join(convert(h, c, table) for h, c in zip(header, r)) for r in samples[:n]])


plain_log("log_rpm.csv", ["omega"], 400)
plain_log("log_kmh.csv", ["speed"], 400)
plain_log("log_ms.csv", ["time"], 50)

points = data_rows(f"{ROOT}/tests/data/field/points.csv")[1:]
write("points_semicolon.csv",
      ["Slip [%];Kappa"] + [";".join([comma(percent(s)), comma(k)]) for s, k in points])
