"""Every benchmark runs in its quick configuration and reports well-formed figures (no speed asserted here)."""

import json
import math

import pytest
from conftest import rlcourse_cli

from rlcourse import bench


@pytest.mark.parametrize("name", bench.available())
def test_quick_benchmark_reports_figures(name):
    figures = bench.run(name, quick=True)
    assert figures and all(isinstance(f, bench.Figure) and f.name for f in figures)
    assert all(isinstance(f.value, (int, float)) and not math.isnan(f.value) for f in figures)
    # the machine-readable form holds every figure, whatever numpy type a value or its `ok` came as
    plain = json.loads(bench.to_json(name, figures))
    assert plain["benchmark"] == name and len(plain["figures"]) == len(figures)
    assert all(f["ok"] in (True, False, None) for f in plain["figures"])


def test_bench_json_ends_with_one_object():
    out = rlcourse_cli("bench", "grading", "--quick", "--json")
    assert out.returncode == 0, out.stderr
    last = json.loads(out.stdout.strip().splitlines()[-1])
    assert last["benchmark"] == "grading" and last["figures"][0]["unit"] == "ms"
