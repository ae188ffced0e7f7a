"""The student's and instructor's doors: `rlcourse check/list/grade/validate` as a user types them."""

from __future__ import annotations

import csv
import hashlib
import json

import pytest
from conftest import ROOT, rlcourse_cli, with_answer, write_nb

from rlcourse.course import load


def test_list_shows_exercises_and_points():
    out = rlcourse_cli("list")
    assert out.returncode == 0
    assert "ex1  RBF function approximation on Mountain Car" in out.stdout and "10 points autograded" in out.stdout


def test_check_solution_json_is_one_object_at_full_marks():
    out = rlcourse_cli("check", "ex1", "--notebook", "solutions/ex1/ex1.ipynb", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)  # exactly one JSON object, nothing else on stdout
    assert result["exercise"] == "ex1" and result["score"] == result["max_score"] == 10.0
    q1 = result["questions"][0]
    assert set(q1) == {"id", "points", "max_points", "verdict", "message", "checks"} and q1["verdict"] == "pass"
    assert {"name", "verdict", "message"} <= set(q1["checks"][0]) and q1["checks"][0]["verdict"] == "pass"
    assert result["questions"][-1]["verdict"] == "manual"


def test_check_default_is_the_student_notebook_and_misses_points():
    out = rlcourse_cli("check", "ex1")
    assert out.returncode == 1
    assert (
        "Question q1 (rbf_features): 0/2  error — one state, a batch of states, a width per dimension: "
        "not implemented yet"
    ) in out.stdout
    assert "Question q6 (why RBFs generalise (manual)): manual" in out.stdout
    assert out.stdout.startswith(f"Grading {ROOT / 'exercises/ex1/ex1.ipynb'} (the course's copy")
    assert out.stdout.strip().endswith(
        "Total: 0/10 (plus 2 points graded by hand); public checks only: the hidden "
        "checks of the official grading may change it"
    )


def test_check_grades_the_notebook_of_the_current_folder_and_says_so_first(tmp_path, ex1_solution):
    write_nb(tmp_path / "ex1.ipynb", ex1_solution)
    out = rlcourse_cli("check", "ex1", "--question", "q2", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == f"Grading {tmp_path / 'ex1.ipynb'} (the ex1.ipynb in this folder)"
    assert lines[1] == "Question q2 (q_values): 1/1  pass"
    assert lines[-1] == "Total: 1/1; public checks only: the hidden checks of the official grading may change it"
    assert out.stderr.splitlines() == ["checked q2 (1 of 1): 1/1"]  # progress, one line per question off a terminal


def test_check_elsewhere_grades_the_course_copy_and_says_what_it_looked_for(tmp_path):
    out = rlcourse_cli("check", "ex1", "--question", "q2", "--json", cwd=tmp_path)
    assert out.returncode == 1
    course_copy = ROOT / "exercises/ex1/ex1.ipynb"
    assert out.stderr.splitlines()[0] == (
        f"Grading {course_copy} (the course's copy: there is no ex1.ipynb in this "
        "folder; give --notebook PATH to grade another file)"
    )
    assert json.loads(out.stdout)["notebook"] == str(course_copy)


def test_check_line_teaches_expected_got_input_and_hint(tmp_path, ex1_solution):
    nb = with_answer(
        ex1_solution,
        "ex1-q4-answer",
        """\
def sarsa_update(weights, phi, action, reward, phi_next, action_next, terminated, alpha, gamma):
    weights = np.array(weights, dtype=float)
    delta = reward + gamma * weights[action_next] @ phi_next - weights[action] @ phi
    weights[action] += alpha * delta * phi
    return weights""",
    )
    out = rlcourse_cli("check", "ex1", "--notebook", str(write_nb(tmp_path / "ex1.ipynb", nb)))
    assert out.returncode == 1
    line = next(x for x in out.stdout.splitlines() if x.startswith("Question q4"))
    assert line.startswith(
        "Question q4 (sarsa_update): 2.25/3  fail — a terminal step: values differ beyond the "
        "tolerance (atol 1e-8, rtol 1e-6): largest difference "
    )
    assert ", got " in line and "on input terminated=True" in line and "hint: at a terminal transition" in line
    as_json = json.loads(rlcourse_cli("check", "ex1", "--notebook", str(tmp_path / "ex1.ipynb"), "--json").stdout)
    q4 = next(q for q in as_json["questions"] if q["id"] == "q4")
    failed = [(c["name"], c["verdict"]) for c in q4["checks"] if c["verdict"] != "pass"]
    assert failed == [("a terminal step", "fail")] and q4["message"].startswith("a terminal step: values differ")


def test_unusable_notebooks_exit_2_with_one_sentence(tmp_path):
    (tmp_path / "bad.ipynb").write_text("not json")
    for path, fragment in [
        (tmp_path / "missing.ipynb", "there is no notebook"),
        (tmp_path / "bad.ipynb", "not a valid notebook"),
    ]:
        out = rlcourse_cli("check", "ex1", "--notebook", str(path))
        assert out.returncode == 2 and fragment in out.stderr and "Traceback" not in out.stderr
    out = rlcourse_cli("check", "ex9")
    assert out.returncode == 2 and "unknown exercise 'ex9'" in out.stderr


def test_grade_a_folder_writes_json_and_csv_and_leaves_submissions_alone(tmp_path, ex1_solution):
    subs = tmp_path / "submitted"
    write_nb(subs / "alice" / "ex1.ipynb", ex1_solution)
    write_nb(subs / "bob" / "ex1" / "ex1.ipynb", json.loads((ROOT / "exercises/ex1/ex1.ipynb").read_text()))
    (subs / "carol").mkdir()
    (subs / "carol" / "ex1.ipynb").write_text("{")
    digests = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in subs.rglob("*.ipynb")}
    out = rlcourse_cli("grade", "ex1", str(subs), "--out", str(tmp_path / "out"), "--jobs", "2")
    assert out.returncode == 0, out.stderr
    rows = {r["student"]: r for r in csv.DictReader(open(tmp_path / "out" / "grades.csv"))}
    assert list(rows["alice"]) == ["student", "q1", "q2", "q3", "q4", "q5", "total"]
    assert float(rows["alice"]["total"]) == 10 and float(rows["bob"]["total"]) == 0
    assert float(rows["carol"]["total"]) == 0
    carol = json.loads((tmp_path / "out" / "carol.json").read_text())
    assert "not a valid notebook" in carol["error"]
    assert {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in subs.rglob("*.ipynb")} == digests
    assert "needs a look: carol: " in out.stdout and "needs a look: alice" not in out.stdout
    feedback = (tmp_path / "out" / "feedback" / "bob.md").read_text()
    assert "## q1: 0 / 2 — error" in feedback and "(hidden)" in feedback and "def " not in feedback

    # resumable: nothing changed, nothing regraded; a changed submission is regraded; --force regrades all
    again = rlcourse_cli("grade", "ex1", str(subs), "--out", str(tmp_path / "out"), "--no-progress")
    assert "0 graded, 3 unchanged" in again.stdout
    write_nb(subs / "bob" / "ex1" / "ex1.ipynb", ex1_solution)
    again = rlcourse_cli(
        "grade",
        "ex1",
        str(subs),
        "--out",
        str(tmp_path / "out"),
        "--no-progress",
        "--gradebook",
        str(tmp_path / "nbgrader"),
    )
    assert "1 graded, 2 unchanged" in again.stdout, again.stdout + again.stderr
    rows = {r["student"]: r for r in csv.DictReader(open(tmp_path / "out" / "grades.csv"))}
    assert float(rows["bob"]["total"]) == 10
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{tmp_path / 'nbgrader' / 'gradebook.db'}") as gb:
        assert gb.find_submission("ex1", "bob").score == 10 and gb.find_submission("ex1", "carol").score == 0
    forced = rlcourse_cli("grade", "ex1", str(subs), "--out", str(tmp_path / "out"), "--no-progress", "--force")
    assert "3 graded, 0 unchanged" in forced.stdout


@pytest.mark.parametrize("exercise", [ex.id for ex in load(ROOT).exercises])
def test_validate_every_exercise(exercise):
    # one exercise per test, so that the two test workers share the longest job of the suite
    out = rlcourse_cli("validate", exercise)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "NOT" not in out.stdout and f"{exercise} solution" in out.stdout
