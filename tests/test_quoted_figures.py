"""Measured figures quoted in prose (lecture markdown, README, course.toml comments) are the committed benchmark
figures: each quote in data/bench/quotes.toml occurs in its file and rounds from the figure it names in
data/bench/<benchmark>.json, the `rlcourse bench <benchmark> --json` output committed there."""

from __future__ import annotations

import json
import math
from decimal import Decimal

import nbformat
import pytest
from conftest import ROOT

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

BENCH = ROOT / "data" / "bench"
QUOTES = tomllib.loads((BENCH / "quotes.toml").read_text())["quote"]


def prose(path: str) -> str:
    """The text a reader sees: a notebook's markdown cells, any other file as it is."""
    if path.endswith(".ipynb"):
        nb = nbformat.read(ROOT / path, as_version=4)
        return "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    return (ROOT / path).read_text()


def figure(benchmark: str, name: str) -> dict:
    """The one figure of the committed benchmark output whose name starts with ``name``."""
    data = json.loads((BENCH / f"{benchmark}.json").read_text())
    assert data["benchmark"] == benchmark
    matches = [f for f in data["figures"] if f["name"].startswith(name)]
    assert len(matches) == 1, f"{benchmark}: {len(matches)} figures named {name!r}…"
    return matches[0]


def test_every_committed_benchmark_output_is_one_benchmark_object():
    from rlcourse import bench

    for path in BENCH.glob("*.json"):
        data = json.loads(path.read_text())
        assert data["benchmark"] == path.stem and path.stem in bench.available()
        assert data["figures"] and all({"name", "value", "unit"} <= set(f) for f in data["figures"])


@pytest.mark.parametrize("quote", QUOTES, ids=lambda q: f"{q['file']}: {q['value']}")
def test_quoted_figure_matches_the_committed_benchmark(quote):
    assert quote["text"] in prose(quote["file"]), f"{quote['file']} no longer says {quote['text']!r}"
    assert quote["value"] in quote["text"]
    measured = figure(quote["benchmark"], quote["figure"])
    if quote.get("in_reference"):  # a detail the benchmark prints beside the value, e.g. a confidence interval
        assert quote["value"].replace("−", "-") in measured["reference"], (quote["value"], measured["reference"])
        return
    quoted = Decimal(quote["value"].replace("−", "-").replace(" ", ""))  # "9 000" and a typographic minus
    step = Decimal(1).scaleb(quoted.as_tuple().exponent)  # the quote's last digit: 1.46 -> 0.01, 18 -> 1
    assert math.isclose(float(quoted), measured["value"], abs_tol=float(step) / 2 + 1e-12), (
        f"{quote['file']} quotes {quote['value']}, {quote['benchmark']} measured {measured['value']}"
    )


def test_every_time_limit_leaves_its_margin_over_the_measured_solution():
    """course.toml's limits against the committed `rlcourse bench grading` figures: each question's time limit
    and each exercise's call limit is at least LIMIT_MARGIN times what the solution took (lowering a limit, or
    slowing a check, fails here once the benchmark is rerun and committed)."""
    from rlcourse.bench.grading import LIMIT_MARGIN
    from rlcourse.course import load

    course = load(check_notebooks=False)
    for ex in course.exercises:
        for q in ex.autograded:
            measured = figure("grading", f"{ex.id} {q.id} on the solution, wall time")["value"]
            assert measured * LIMIT_MARGIN <= ex.time_limit_of(q), f"{ex.id} {q.id}: {measured:.1f} s measured"
        if ex.call_limit is not None:
            measured = figure("grading", f"{ex.id} on the solution, longest call")["value"]
            assert measured * LIMIT_MARGIN <= ex.call_limit, f"{ex.id}: longest call {measured:.2f} s measured"
