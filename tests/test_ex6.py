"""ex6: the q6 learning harness and its verdict, and the check modules' diagnoses of common mistakes."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import public_checks

from rlcourse.navigation import check as nc
from rlcourse.navigation.action_cells import ring_update
from rlcourse.navigation.gabor import gabor_amplitudes, gabor_kernel
from rlcourse.navigation.view_cells import should_recruit

ROOT = Path(__file__).resolve().parents[1]


def _public():
    return public_checks("ex6")


TINY = replace(
    nc.LEARNING_CONFIG, n_trials=2, exploration_steps=20, max_trial_steps=15, n_wavelengths=2, n_orientations=2
)


def test_learning_check_returns_plain_latencies_for_both_conditions():
    tiny = TINY
    got = nc.learning_check(gabor_kernel, gabor_amplitudes, should_recruit, ring_update, seeds=(0, 1), config=tiny)
    assert set(got["latencies"]) == {"ring", "no_ring"}
    for label in ("ring", "no_ring"):
        lat = np.array(got["latencies"][label])
        assert lat.shape == (2, 2) and lat.dtype.kind == "i" and (1 <= lat).all() and (lat <= 15).all()
        assert all(isinstance(n, int) and n > 0 for n in got["n_cells"][label])
    # the given functions are the library's: the same numbers as the library's own run
    again = nc.learning_check(seeds=(0, 1), config=tiny)
    assert again["latencies"] == got["latencies"]
    # one condition, then the other added to it: the same result (q6 runs no-ring only when the latency falls)
    ring = nc.learning_check(seeds=(0, 1), config=tiny, conditions=("ring",))
    assert set(ring["latencies"]) == {"ring"} and nc.verdict(ring)[1] is None
    both = nc.learning_check(seeds=(0, 1), config=tiny, conditions=("no_ring",), into=ring)
    assert both["latencies"] == got["latencies"] and both["n_cells"] == got["n_cells"]


class InProcessStudent:
    """What q6 sees of a student's process, in this one: ``student.NAME(...)`` and ``student.run(...)`` with the
    student's functions given as ``student_ref`` tokens (here the library's pieces, or ``replace``d ones)."""

    def __init__(self, **replace):
        self.functions = {
            "gabor_kernel": gabor_kernel,
            "gabor_amplitudes": gabor_amplitudes,
            "should_recruit": should_recruit,
            "ring_update": ring_update,
            **replace,
        }
        self.runs = []

    def __getattr__(self, name):
        return self.functions[name]

    def run(self, target, *args):
        module, name = target.split(":")
        assert module == "rlcourse.navigation.check"
        self.runs.append(name)
        args = [self.functions[a["__student__"]] if isinstance(a, dict) else a for a in args]
        return getattr(nc, name)(*args)


def test_wired_pieces_give_the_library_run_and_send_the_bank_once_per_run():
    student = InProcessStudent()
    got = nc.learning_check(**nc.wired_functions(student), seeds=(0, 1), config=TINY)
    assert got["latencies"] == nc.learning_check(seeds=(0, 1), config=TINY)["latencies"]
    sends = [name for name in student.runs if name == "amplitudes_probe"]
    assert len(sends) > 4 and "ring_step_probe" in student.runs


def test_wired_pieces_refuse_what_the_experiment_cannot_use():
    from rlcourse.grading.checks import CheckFailed

    for wrong in (
        {"gabor_kernel": lambda *a: 0.0},
        {"gabor_amplitudes": lambda image, k, loc: image},
        {"should_recruit": lambda a, t, m: np.zeros_like(a)},
        {"ring_update": lambda w, a, *rest: np.full(w.shape, np.nan)},
        {"ring_update": lambda w, a, *rest: w},  # no step: nothing can be learnt
        {"should_recruit": lambda a, t, m: False},
    ):  # no view cell: nothing to learn on
        with pytest.raises(CheckFailed, match="the q6 experiment"):
            nc.learning_check(**nc.wired_functions(InProcessStudent(**wrong)), seeds=(0,), config=TINY)


def test_verdict_thresholds():
    falling = [[100] * 5 + [50] * 10 + [10] * 5, [200] * 5 + [20] * 15, [400] * 20]
    flat = [[30] * 20] * 3
    ok_fall, ok_ring, summary = nc.verdict(
        {"latencies": {"ring": falling, "no_ring": flat}, "n_cells": {"ring": [500, 500, 500]}}, factor=2.0
    )
    assert ok_fall  # ratios 10, 10, 1: median 10
    assert not ok_ring  # totals 1050, 1300, 8000 (10350 in all) against 600 each (1800)
    assert "median of seeds" in summary and "10350 in all" in summary
    # the ring's total is over all seeds: one seed where the ring loses does not decide
    mixed = {
        "latencies": {"ring": [[5] * 20, [20] * 20, [20] * 20], "no_ring": [[100] * 20, [15] * 20, [15] * 20]},
        "n_cells": {"ring": [500, 500, 500]},
    }
    assert nc.verdict(mixed)[1]  # 900 against 2600 in all, though the ring loses on two seeds (400 against 300)
    assert np.allclose(nc.fall_ratios(falling), [10.0, 10.0, 1.0])


def test_kernel_diagnosis_names_the_mistake():
    public = _public()
    args = (15, 6.0, np.pi / 6, 3.0)
    assert "degrees" in public._kernel_diagnosis(gabor_kernel(15, 6.0, np.deg2rad(np.pi / 6), 3.0), *args)
    assert "swapped" in public._kernel_diagnosis(gabor_kernel(15, 3.0, np.pi / 6, 6.0), *args)
    assert "complex" in public._kernel_diagnosis(gabor_kernel(*args).real, *args)


def test_ring_hint_names_the_missing_wraparound():
    public = _public()
    w, phi = public.update_case(0)
    n = np.arange(120)
    no_wrap = w + 0.5 * np.exp(-(np.abs(n - 1) ** 2) / 18)[:, None] * phi[None, :]
    assert "neighbours" in public._ring_hint(no_wrap, w, phi, 1, 1.0, 0.5, 3.0)


def test_notebook_states_the_checks_rules():
    """The q6 text states the check's seeds, factor and ring rule (its reference figures are quotes of the navigation
    benchmark, tested with the other quotes)."""
    import json

    cells = json.loads((ROOT / "solutions/ex6/ex6.ipynb").read_text())["cells"]
    text = next("".join(c["source"]) for c in cells if "".join(c["source"]).startswith("## q6")).replace("\n", " ")
    assert f"seeds {', '.join(map(str, nc.LEARNING_SEEDS))} " in text
    assert f"is at least {nc.FACTOR:g}," in text
    assert nc.RING_RULE.removeprefix("the ").rstrip(".") in text
