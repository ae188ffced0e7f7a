"""ex5's grading harness (rlcourse.grading.probes: the no-free-lunch average) and manifest, beyond `rlcourse validate ex5`.

The harness is run here with the library's nfl_average in place of a student's: it must relay the theorem's exact 1/2
and the training labels the learner was shown (the checks count them in the checker), an answer that never asks the
learner shows none, and its result must cross the wire.
"""

from __future__ import annotations

import importlib
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from conftest import public_checks

from rlcourse import course as course_mod
from rlcourse.grading import engine, probes
from rlcourse.no_free_lunch import nfl

ROOT = Path(__file__).resolve().parents[1]

LEARNERS = sorted(probes.nfl_learners())


def _public():
    return public_checks("ex5")


@pytest.mark.parametrize("name", LEARNERS)
def test_the_recording_learner_sees_every_labeling_of_the_library_average(name):
    learner, shown = probes.recording_learner(name, 4)
    # the theorem's 1/2 for learners that predict labels; the abstaining ones answer on 1 and 0 of the 4 test inputs
    want = {"abstaining": Fraction(1, 8), "never right": Fraction(0)}.get(name, Fraction(1, 2))
    assert nfl.nfl_average(learner, 3, [0, 1, 2, 4]) == want
    assert len(shown) == 2**4  # the library calls once per training labeling
    assert _public().distinct_labelings(np.array(shown), 4) == 2**4


def test_distinct_labelings_counts_only_0_1_rows_of_length_k():
    count = _public().distinct_labelings
    shown = np.array([[0, 1], [0, 1], [1, 1], [-1, -1]])
    assert count(shown, 2) == 2  # a repeat counts once, a malformed call not at all
    assert count(shown, 3) == 0 and count(np.zeros((0, 2)), 2) == 0
    assert count(np.zeros((5, 0)), 0) == 1  # no training input: one (empty) labeling


@pytest.mark.parametrize("name", LEARNERS)
def test_plain_learner_is_one_row_of_the_batched_learner(name):
    inputs = nfl.all_inputs(3)
    train, test = [0, 3, 5], [1, 2, 4, 6, 7]
    rng = np.random.default_rng(0)
    labelings = rng.integers(0, 2, (4, len(train)))
    batched = np.asarray(probes.nfl_learners()[name](inputs[train], labelings, inputs[test]))
    plain = probes.plain_nfl_learner(name)
    for row, y in enumerate(labelings):
        got = plain(inputs[train], list(y), inputs[test])
        assert got.shape == (len(test),)
        np.testing.assert_array_equal(got, batched[row])


def test_an_answer_that_never_asks_the_learner_is_noticed():
    learner, shown = probes.recording_learner("majority", 2)
    assert (lambda learner, n_bits, train: Fraction(1, 2))(learner, 3, [0, 7]) == Fraction(1, 2) and shown == []


def test_a_malformed_call_is_recorded_as_such():
    learner, shown = probes.recording_learner("constant 0", 2)
    learner(np.zeros((2, 2)), [0, 2], np.zeros((1, 2)))
    assert shown[0].tolist() == [-1, -1] and _public().distinct_labelings(np.array(shown), 2) == 0


def test_unknown_learner_is_refused():
    with pytest.raises(ValueError, match="unknown learner"):
        probes.plain_nfl_learner("oracle")


@pytest.fixture(scope="module")
def ex5():
    return course_mod.load(check_notebooks=False).exercise("ex5")


def test_withheld_references_are_the_questions_answers(ex5):
    assert "rlcourse.grading.probes" in ex5.preload and "rlcourse.no_free_lunch.nfl" in ex5.preload
    for target in ex5.withhold:
        module, name = target.split(":")
        assert callable(getattr(importlib.import_module(module), name)), target
    asked = {"fit_two_points", "predict", "augment", "off_training_set_accuracy", "nfl_average", "example1_features"}
    assert asked <= {t.split(":")[1] for t in ex5.withhold}


def test_quiz_pays_levels_above_judging_alike_and_names_no_statement(ex5):
    checks = [c for c in engine.load_checks(ex5, hidden=True) if c.question == "q8"]
    public = [c for c in checks if not c.hidden]
    assert len(public) == 1  # the format only
    # 15 statements; judging each quiz's statements alike gets at best 2 + 2 + 4 + 2 = 10: levels 11..15
    assert [c.name for c in checks if c.hidden] == [
        f"at least {n} of 15 statements judged right" for n in range(11, 16)
    ]
