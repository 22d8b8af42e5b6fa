"""The worked example of docs/python.md runs (in a scratch directory) and writes the
header the tool writes from the same curves, and the plot."""

import os
import re

import traction
from conftest import SOURCE_DIR, run_cli


def test_docs_example_runs_and_its_header_is_the_tools(tmp_path, monkeypatch):
    text = open(os.path.join(SOURCE_DIR, "docs", "python.md")).read()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "docs/python.md", "exec"), {})
    assert (tmp_path / "family.png").stat().st_size > 1000
    run_cli("--curves", "drawbar.csv", "--out", "cli.hpp", "-q", cwd=tmp_path)
    assert (tmp_path / "cli.hpp").read_bytes() == (tmp_path / "traction_params.hpp").read_bytes()
