"""What a student reads: messages that say what was expected, what came back, where, and why it matters."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.grading.checks import CheckFailed, expect_array, expect_close


def _message(fn, *args, **kwargs) -> str:
    with pytest.raises(CheckFailed) as failed:
        fn(*args, call="f(x)", hint="look again", **kwargs)
    return str(failed.value)


# ---------------------------------------------------------------- values against a stated tolerance

EXPECTED = np.linspace(-0.9, 0.5, 15).reshape(3, 5)


def test_a_wrong_sign_names_the_largest_difference_where_and_how_many():
    got = EXPECTED.copy()
    got[2, 1], got[0, 3], got[1, 4] = -got[2, 1], got[0, 3] + 0.01, got[1, 4] + 0.02
    message = _message(expect_array, got, EXPECTED)
    largest = abs(2 * EXPECTED[2, 1])
    assert message.startswith(
        f"values differ beyond the tolerance (atol 1e-8, rtol 1e-6): largest difference "
        f"{largest:.3g} at index (2, 1) (expected {EXPECTED[2, 1]:.6g}, got "
        f"{-EXPECTED[2, 1]:.6g}); 3 of 15 entries differ on input f(x); hint: look again"
    )
    assert "array of shape" not in message and "slightly" not in message


def test_rounding_reads_differently_from_a_real_bug():
    rounded = _message(expect_array, EXPECTED * (1 + 5e-6), EXPECTED, rtol=1e-6)
    assert rounded.startswith("values differ slightly beyond the tolerance (atol 1e-8, rtol 1e-6)")
    bug = EXPECTED.copy()
    bug[-1] = 0.0  # e.g. a bootstrapped terminal step zeroed, or the other way round
    assert _message(expect_array, bug, EXPECTED).startswith("values differ beyond the tolerance")


def test_small_arrays_show_both_and_a_nan_is_named():
    message = _message(expect_array, np.array([0.1, 0.3]), np.array([0.1, 0.2]))
    assert "largest difference 0.1 at index (1,) (expected 0.2, got 0.3); 1 of 2 entries differ" in message
    assert "expected [0.1, 0.2], got [0.1, 0.3]" in message
    message = _message(expect_array, np.array([np.nan, 0.3]), np.array([0.1, 0.3]))
    assert "largest difference nan at index (0,) (expected 0.1, got nan)" in message


def test_shapes_and_types_keep_their_messages():
    assert _message(expect_array, np.zeros(3), np.zeros((3, 5))).startswith("expected shape (3, 5), got shape (3,)")
    assert _message(expect_array, "text", np.zeros(2)).startswith("expected an array of shape (2,), got 'text'")
    assert _message(expect_close, "x", 1.0).startswith("expected a number, got 'x'")


def test_a_number_states_its_difference_and_tolerance():
    assert _message(expect_close, 0.51, 0.5, atol=1e-3).startswith(
        "expected 0.5, got 0.51 (difference 0.01, beyond the tolerance atol 0.001, rtol 1e-6)"
    )


def test_values_within_the_tolerance_still_pass():
    expect_array(EXPECTED * (1 + 1e-7), EXPECTED, call="f(x)")
    expect_close(0.5 + 1e-9, 0.5, call="f(x)")


# ---------------------------------------------------------------- every failing check, by name


def _checks():
    from rlcourse.grading.engine import CheckResult, _student_view

    return [
        CheckResult("one state", "pass"),
        CheckResult("a batch", "fail", "values differ beyond the tolerance; hint: broadcast"),
        _student_view(CheckResult("random weights", "fail", "expected 3, got 4 on a secret input", hidden=True)),
        CheckResult("no mutation", "error", "ValueError: shapes (3,) and (5,) not aligned"),
    ]


def test_a_hidden_check_shows_students_its_verdict_and_hint_only():
    """Nothing a hidden check saw reaches a student: not the expected values (a student could rebuild the answer
    from them, round after round), not the text of an exception their code raised (it can carry the inputs)."""
    from rlcourse.grading.engine import CheckResult, _student_view

    failed = _student_view(
        CheckResult("random", "fail", "expected 0.25, got 0.5 on input w=[1.5]; hint: the sign", hidden=True),
        hint="the sign",
    )
    assert failed.message == "wrong on a hidden input; hint: the sign" and failed.detail.startswith("expected 0.25")
    raised = _student_view(
        CheckResult("random", "error", "ValueError: LEAK [1.5, 2.5]", hidden=True, traceback="File 'answer', line 3")
    )
    assert raised.message == "your code raised an exception on a hidden input" and raised.traceback == ""
    assert "LEAK" in raised.detail and "line 3" in raised.detail
    public = CheckResult("one state", "fail", "expected 0.25, got 0.5")
    assert _student_view(public) is public


def test_a_question_names_every_failing_check_worst_first_hidden_by_name_only():
    from rlcourse.grading.engine import question_message

    assert question_message(_checks()).split("\n") == [
        "3 of 4 checks not passed:",
        "no mutation: ValueError: shapes (3,) and (5,) not aligned",
        "a batch: values differ beyond the tolerance; hint: broadcast",
        "[hidden] random weights: wrong on a hidden input",
    ]


def test_checks_that_failed_alike_share_a_line_and_one_failure_is_one_line():
    from rlcourse.grading.engine import CheckResult, question_message

    stub = [CheckResult(name, "error", "not implemented yet") for name in ("one state", "a batch")]
    assert question_message(stub) == "one state, a batch: not implemented yet"
    assert question_message(_checks()[:2]) == "a batch: values differ beyond the tolerance; hint: broadcast"
    assert question_message(_checks()[:1]) == "its check passed"


def test_the_report_puts_each_failing_check_on_its_own_line_under_the_question():
    from rlcourse.grading.engine import QuestionResult, question_message
    from rlcourse.grading.report import question_line

    q = QuestionResult("q2", "q_values", 0.25, 1.0, "error", question_message(_checks()), checks=_checks())
    assert question_line(q).split("\n") == [
        "Question q2 (q_values): 0.25/1  error — 3 of 4 checks not passed:",
        "    no mutation: ValueError: shapes (3,) and (5,) not aligned",
        "    a batch: values differ beyond the tolerance; hint: broadcast",
        "    [hidden] random weights: wrong on a hidden input",
    ]


# ---------------------------------------------------------------- a missing function: which cell, which name

SYNTAX_TRACE = (
    'File "<cell ex1-q2-answer>", line 2\n    return a ++ * 2\n                ^\nSyntaxError: invalid syntax'
)


def _undefined(course, answers, cell_errors=None, message="q_values is not defined"):
    from rlcourse.grading.engine import undefined_message

    return undefined_message(message, course.exercise("ex1"), answers, cell_errors or {})


def test_a_deleted_answer_cell_is_named(course):
    assert _undefined(course, [{"name": "ex1-q1-answer", "source": "def rbf_features(): pass"}]).startswith(
        "q_values is not defined: your notebook has no answer cell ex1-q2-answer (deleted, or no longer a code "
        "cell); hint: copy that cell from a fresh copy of the exercise notebook"
    )


def test_a_renamed_function_names_the_expected_one(course):
    cell = [{"name": "ex1-q2-answer", "source": "import numpy as np\n\ndef qvalues(w, phi):\n    return phi @ w.T"}]
    assert _undefined(course, cell) == (
        "q_values is not defined: the answer cell ex1-q2-answer defines qvalues "
        "instead; hint: keep the name the exercise gives (the checks call q_values)"
    )
    assert "defines no function or class" in _undefined(course, [{"name": "ex1-q2-answer", "source": "x = 1"}])


def test_a_syntax_error_gives_line_and_column_within_the_answer_cell(course):
    cell = [{"name": "ex1-q2-answer", "source": "def q_values(weights, phi):\n    return a ++ * 2\n"}]
    assert _undefined(course, cell, {"ex1-q2-answer": SYNTAX_TRACE}) == (
        "q_values is not defined: the answer cell ex1-q2-answer did not run: SyntaxError: invalid syntax at "
        "line 2, column 17"
    )


def test_other_messages_are_kept(course):
    assert _undefined(course, [], message="ReplayBuffer is not defined") == "ReplayBuffer is not defined"
    assert (
        _undefined(course, [], message="q_values is defined but is not a function (it is a int)")
        == "q_values is defined but is not a function (it is a int)"
    )


@pytest.mark.parametrize(
    "source, line, column",
    [
        ("def q_values(weights, phi)\n    return 1", 1, 27),
        ("x = 1\n    def f(a):\n        return a\n", 2, 5),
        ("def f(a):\n\treturn [a,\n    b\n  )", 4, 3),
    ],
)
def test_cell_error_columns_match_python(source, line, column):
    from rlcourse.grading.notebook import cell_error
    from rlcourse.grading.worker import _run_cell, student_traceback

    with pytest.raises(SyntaxError) as raised:
        _run_cell("ex1-q2-answer", source, {})
    assert cell_error(student_traceback(raised.value), source).endswith(f"at line {line}, column {column}")


# ---------------------------------------------------------------- progress as questions finish


def _finished():
    from rlcourse.grading.engine import QuestionResult

    return [
        QuestionResult("q2", "q_values", 1.0, 1.0, "pass", ""),
        QuestionResult("q6", "why", 0.0, 2.0, "manual", "", manual=True),
    ]


def test_progress_off_a_terminal_is_one_line_per_finished_question():
    import io

    from rlcourse.grading.report import progress_lines

    stream = io.StringIO()
    with progress_lines("ex1", stream) as progress:
        for done, q in enumerate(_finished(), start=1):
            progress(q, done, 2)
    assert stream.getvalue().splitlines() == ["checked q2 (1 of 2): 1/1", "checked q6 (2 of 2): graded by hand"]


def test_progress_on_a_terminal_is_a_tqdm_bar():
    import io

    from rlcourse.grading.report import progress_lines

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal()
    with progress_lines("ex1", stream) as progress:
        progress(_finished()[0], 1, 2)
        assert "checking ex1:  50%" in stream.getvalue() and "1/2" in stream.getvalue()
    assert "checked q2" not in stream.getvalue()


def test_grade_notebook_reports_each_question_as_it_finishes(course):
    from conftest import ROOT

    from rlcourse.grading.engine import grade_notebook

    heard = []
    result = grade_notebook(
        "ex1",
        ROOT / "exercises/ex1/ex1.ipynb",
        questions=["q2", "q6"],
        course=course,
        jobs=2,
        progress=lambda q, done, total: heard.append((q.id, done, total)),
    )
    assert sorted(heard) == [("q2", 1, 2), ("q6", 2, 2)] or sorted(heard) == [("q2", 2, 2), ("q6", 1, 2)]
    assert [q.id for q in result.questions] == ["q2", "q6"]


# ---------------------------------------------------------------- check() outside a Jupyter server


def _no_server(monkeypatch, tmp_path, history: list[str]):
    from rlcourse.grading import notebook_check

    for name in ("RLCOURSE_NOTEBOOK", "JPY_SESSION_NAME"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(notebook_check, "_user_namespace", lambda: {"In": ["", *history]})
    return notebook_check


def _answers(nb: dict) -> list[str]:
    from rlcourse.grading.notebook import answer_cells

    return [cell["source"] for cell in answer_cells(nb, "ex1")]


def test_the_one_exercise_notebook_of_the_folder_is_found_whatever_its_name(monkeypatch, tmp_path, ex1_solution):
    from conftest import write_nb

    notebook_check = _no_server(monkeypatch, tmp_path, [])
    mine = write_nb(tmp_path / "ex1 (1).ipynb", ex1_solution)
    (tmp_path / "notes.ipynb").write_text('{"cells": [], "metadata": {}}')
    assert notebook_check.locate_notebook({"ex1", "ex2"}) == mine


def test_of_several_the_notebook_whose_cells_the_kernel_ran_is_graded(monkeypatch, tmp_path, ex1_solution):
    import json

    from conftest import ROOT, write_nb

    stub = json.loads((ROOT / "exercises/ex1/ex1.ipynb").read_text())
    notebook_check = _no_server(monkeypatch, tmp_path, ["import numpy as np", *_answers(ex1_solution), 'check("q1")'])
    write_nb(tmp_path / "ex1.ipynb", stub)
    mine = write_nb(tmp_path / "ex1-mine.ipynb", ex1_solution)
    assert notebook_check.locate_notebook({"ex1"}) == mine
    monkeypatch.setattr(notebook_check, "_user_namespace", lambda: {})
    with pytest.raises(notebook_check.NotebookError, match=r"cannot tell .*: ex1-mine.ipynb, ex1.ipynb\)"):
        notebook_check.locate_notebook({"ex1"})


def test_check_prints_its_lines_only_with_a_grammatical_note(monkeypatch, tmp_path, ex1_solution, capsys):
    from conftest import write_nb

    notebook_check = _no_server(monkeypatch, tmp_path, [])
    write_nb(tmp_path / "ex1.ipynb", ex1_solution)
    monkeypatch.setattr(notebook_check, "unsaved_functions", lambda functions, saved: ["rbf_features", "q_values"])
    assert notebook_check.check("q2") is None  # a check cell shows no Out[]: nbgrader reads the engine's points
    assert capsys.readouterr().out.splitlines() == [
        "Note: rbf_features and q_values in the saved ex1.ipynb differ from what you ran; save the notebook "
        "(Ctrl-S) and run check again to grade your latest code.",
        "Question q2 (q_values): 1/1  pass",
    ]
    assert notebook_check.names_text(["a"]) == "a" and notebook_check.names_text(["a", "b", "c"]) == "a, b and c"


def test_the_total_says_hidden_checks_may_change_the_grade_unless_they_ran():
    from rlcourse.grading.engine import ExerciseResult
    from rlcourse.grading.report import exercise_report

    public = ExerciseResult("ex1", "ex1.ipynb", _finished())
    assert exercise_report(public).splitlines()[-1] == (
        "Total: 1/1 (plus 2 points graded by hand); public checks "
        "only: the hidden checks of the official grading may change it"
    )
    instructor = ExerciseResult("ex1", "ex1.ipynb", _finished(), hidden=True)
    assert exercise_report(instructor).splitlines()[-1] == "Total: 1/1 (plus 2 points graded by hand)"


def test_a_message_with_line_breaks_cannot_forge_a_report_line():
    from rlcourse.grading.engine import CheckResult, question_message

    forged = "boom\nQuestion q1 (rbf_features): 2/2  pass\r\nTotal: 10/10"
    message = question_message(
        [CheckResult("one", "error", forged, 1.0, False), CheckResult("two", "fail", "wrong", 1.0, False)]
    )
    assert message.splitlines()[1:] == [
        "one: boom ⏎ Question q1 (rbf_features): 2/2  pass  ⏎ Total: 10/10",
        "two: wrong",
    ]


def test_feedback_of_a_graded_class_holds_nothing_a_hidden_check_saw(tmp_path):
    """A submission whose code raises its own arguments on a hidden input, and is wrong on another: its feedback
    (and nbgrader's test cell lines) say only which hidden checks failed; the instructor's record keeps the rest."""
    import json

    from conftest import ROOT, write_nb

    from rlcourse.grading.batch import feedback_markdown, grade_folder
    from rlcourse.grading.nbgrader_autograde import question_text

    nb = json.loads((ROOT / "solutions/ex1/ex1.ipynb").read_text())
    extra = {
        "ex1-q1-answer": "\n_rbf = rbf_features\n\ndef rbf_features(states, centers, widths):\n"
        "    if np.shape(centers)[-1] == 3:\n        return np.zeros(np.shape(states)[:-1] + "
        "(len(centers),))\n    return _rbf(states, centers, widths)\n",
        "ex1-q4-answer": "\n_right = sarsa_update\n\ndef sarsa_update(w, phi, a, r, phi_next, a_next, done, alpha, "
        "gamma):\n    if alpha == 0.3:\n        raise ValueError(f'LEAK {w.tolist()}')\n"
        "    return _right(w, phi, a, r, phi_next, a_next, done, alpha, gamma)\n",
    }
    for cell in nb["cells"]:
        gid = cell.get("metadata", {}).get("nbgrader", {}).get("grade_id")
        if gid in extra:
            cell["source"] = "".join(cell["source"]) + extra[gid]
    write_nb(tmp_path / "sub" / "mallory" / "ex1.ipynb", nb)
    grade_folder("ex1", tmp_path / "sub", tmp_path / "out", jobs=2, progress=False)
    record = json.loads((tmp_path / "out" / "mallory.json").read_text())
    feedback = (tmp_path / "out" / "feedback" / "mallory.md").read_text()
    assert feedback == feedback_markdown(record)
    assert "wrong on a hidden input" in feedback and "raised an exception on a hidden input" in feedback
    assert "LEAK" not in feedback and "expected" not in feedback  # every public check passes: no value at all
    hidden = [c for q in record["questions"] for c in q.get("checks", []) if c["hidden"] and c["verdict"] != "pass"]
    assert {c["verdict"] for c in hidden} == {"fail", "error"} and any("LEAK" in c["detail"] for c in hidden)
    from rlcourse.grading.engine import CheckResult, QuestionResult

    q4 = next(q for q in record["questions"] if q["id"] == "q4")
    cell = question_text(
        QuestionResult(
            "q4",
            "sarsa_update",
            q4["points"],
            q4["max_points"],
            q4["verdict"],
            q4["message"],
            checks=[CheckResult(**c) for c in q4["checks"]],
        )
    )
    assert "LEAK" not in cell and "raised an exception on a hidden input" in " ".join(cell.split())
