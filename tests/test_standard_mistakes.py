"""The standard mistakes of ``rlcourse validate``: constant, zero and input-echoing answers for every graded
function or class, each of which must earn 0 on every question that grades it."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from rlcourse.cli import parser
from rlcourse.grading.notebook import grade_id, read_notebook
from rlcourse.validate import STANDARD_KINDS, StandardMistake, standard_mistakes, validate_standard


def _cell(nb: dict, gid: str) -> str:
    source = next(c["source"] for c in nb["cells"] if grade_id(c) == gid)
    return "".join(source) if isinstance(source, list) else source


def _run(nb: dict, gid: str) -> dict:
    namespace: dict = {"np": np}
    exec(_cell(nb, gid), namespace)  # the solution's own cell: trusted course code
    return namespace


def _by_name(course, ex: str) -> dict[str, StandardMistake]:
    return {m.name: m for m in standard_mistakes(course, course.exercise(ex))}


def test_every_graded_function_alone_and_all_of_them_per_kind(course):
    mistakes = _by_name(course, "ex2")
    functions = ["td_error", "semi_gradient", "full_gradient", "semi_gradient_loss"]  # not quiz_answers
    assert sorted(mistakes) == sorted(f"{k}:{f}" for k in STANDARD_KINDS for f in [*functions, "all"])
    assert mistakes["zeros:semi_gradient"].questions == ("q2", "q5", "q6")
    assert mistakes["echo:all"].questions == ("q1", "q2", "q3", "q4", "q5", "q6")  # the quiz q7 is not faked


@pytest.mark.parametrize(
    "kind, args, expected",
    [
        ("constant", ([1.0, 2.0], 3), 0.0),
        ("constant", (), 0.0),
        ("zeros", ([[1, 2, 3]],), np.zeros((1, 3))),
        ("zeros", (), 0.0),
        ("echo", ("first", 2), "first"),
        ("echo", (), None),
    ],
)
def test_function_variants_return_what_their_kind_says(course, kind, args, expected):
    q_values = _run(_by_name(course, "ex1")[f"{kind}:q_values"].notebook, "ex1-q2-answer")["q_values"]
    got = q_values(*args, anything=1)
    if expected is None:
        assert got is None
    else:
        assert type(got) is type(expected) and np.array_equal(got, expected)


def test_a_class_accepts_anything_and_its_methods_return_what_the_kind_says(course):
    mistakes = _by_name(course, "ex4")
    for kind, expected in [("constant", 0.0), ("zeros", np.zeros(())), ("echo", 32)]:
        cls = _run(mistakes[f"{kind}:ReplayBuffer"].notebook, "ex4-q1-answer")["ReplayBuffer"]
        buffer = cls(1000, 4, seed=0, whatever=1)
        assert np.array_equal(buffer.sample(32), expected) and type(buffer.sample(32)) is type(expected)
        assert np.array_equal(buffer.push(7, 1, 0.5, 7, False), 0.0 if kind != "echo" else 7)


def test_only_the_defining_cell_changes_and_the_solution_is_untouched(course):
    ex = course.exercise("ex1")
    solution = read_notebook(ex.source)
    before = copy.deepcopy(solution)
    mistakes = _by_name(course, "ex1")
    assert solution == before
    single = mistakes["echo:epsilon_greedy"].notebook
    changed = [grade_id(a) for a, b in zip(single["cells"], solution["cells"]) if a != b]
    assert changed == ["ex1-q3-answer"]
    assert _cell(single, "ex1-q3-answer").startswith(_cell(solution, "ex1-q3-answer"))
    every = mistakes["echo:all"].notebook
    assert [grade_id(a) for a, b in zip(every["cells"], solution["cells"]) if a != b] == [
        "ex1-q1-answer",
        "ex1-q2-answer",
        "ex1-q3-answer",
        "ex1-q4-answer",
    ]
    faked = _run(every, "ex1-q4-answer")
    assert faked["sarsa_update"]("w") == "w"


def test_validate_reports_a_variant_that_earns_points_and_passes_one_that_does_not(course, monkeypatch, capsys):
    ex = course.exercise("ex1")
    honest = _by_name(course, "ex1")["constant:q_values"]
    paying = StandardMistake("constant:q_values", read_notebook(ex.source), ("q2",))  # the solution: earns 1
    monkeypatch.setattr(
        "rlcourse.validate.standard_mistakes",
        lambda c, e: [StandardMistake(honest.name, honest.notebook, ("q2",)), paying],
    )
    problems = validate_standard(course, ex)
    assert len(problems) == 1
    assert problems[0].startswith("ex1 standard mistake constant:q_values must earn 0: q2 earns 1 (checks passed: ")
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "ex1 standard constant:q_values: 0 on q2 ok" and out[1].endswith("PAYS")


def test_validate_has_a_standard_only_option():
    args = parser().parse_args(["validate", "ex1", "--standard-only"])
    assert args.standard_only and args.exercises == ["ex1"]


@pytest.mark.parametrize(
    "options, expected",
    [({}, ["exercise", "standard"]), ({"standard_only": True}, ["standard"]), ({"solutions_only": True}, ["exercise"])],
)
def test_the_normal_validate_run_includes_the_standard_mistakes(course, monkeypatch, options, expected):
    from rlcourse import validate as validate_mod

    calls = []
    solution = validate_mod.ExerciseResult("ex1", "ex1.ipynb", [])
    monkeypatch.setattr(
        validate_mod, "validate_exercise", lambda c, ex, solutions_only: calls.append("exercise") or ([], solution)
    )
    monkeypatch.setattr(validate_mod, "validate_standard", lambda c, ex: calls.append("standard") or [])
    assert validate_mod.validate(["ex1"], **options) == 0
    assert calls == expected
