"""`rlcourse grade --gradebook` leaves a gradebook an instructor finishes in nbgrader's formgrader: every submission
listed for manual grading, its manual questions waiting for a grade, the engine's points on the rest, the notebook
as submitted to grade from, the names from a roster; hand grades survive a re-run, and nothing warns."""

from __future__ import annotations

import copy
import hashlib
import json
import shutil
import warnings

import pytest
from conftest import ROOT, rlcourse_cli, with_answer, write_nb
from traitlets.config.loader import PyFileConfigLoader

from rlcourse.grading.batch import RosterError, grade_folder, read_roster

STUB = json.loads((ROOT / "exercises/ex1/ex1.ipynb").read_text())
ROSTER = "id,first_name,last_name,email\nalice,Alice,Adams,alice@example.org\nbob,Bob,Brown,\ncarol,Carol,Clark,\n"
MANUAL = "ex1-q6-answer"  # course.toml: ex1 q6 is graded by hand


def formgrader_api(work, monkeypatch):
    """nbgrader's API as formgrader builds it, from the course's nbgrader configuration (the README's route)."""
    from nbgrader.apps import NbGraderAPI

    monkeypatch.setenv("RLCOURSE_NBGRADER_WORK", str(work))
    config = PyFileConfigLoader("nbgrader_config.py", path=str(ROOT / "autograder")).load_config()
    return NbGraderAPI(config=config)


def grades(work) -> dict:
    """Every grade of ex1 in the gradebook: (student, grade_id) -> (auto, manual, needs a manual grade)."""
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{work / 'gradebook.db'}") as gb:
        return {
            (sub.student.id, g.name): (g.auto_score, g.manual_score, g.needs_manual_grade)
            for sub in gb.assignment_submissions("ex1")
            for nb in sub.notebooks
            for g in nb.grades
        }


def grade_by_hand(work, student: str, score: float) -> None:
    """What formgrader's grade handler does when the instructor enters a score."""
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{work / 'gradebook.db'}") as gb:
        grade = gb.find_grade(MANUAL, "ex1", "ex1", student)
        grade.manual_score, grade.needs_manual_grade = score, False
        gb.db.commit()


@pytest.fixture(scope="module")
def graded(tmp_path_factory, ex1_solution):
    """A class of two (the solution, the untouched stub) graded once into a gradebook, with a roster that also
    lists a student who handed nothing in; the warnings of that first gradebook write are kept."""
    tmp = tmp_path_factory.mktemp("formgrader")
    subs, out, work = tmp / "subs", tmp / "out", tmp / "work"
    write_nb(subs / "alice" / "ex1.ipynb", ex1_solution)
    write_nb(subs / "bob" / "ex1.ipynb", STUB)
    (tmp / "roster.csv").write_text(ROSTER)
    digests = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in subs.rglob("*.ipynb")}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = grade_folder("ex1", subs, out, gradebook=work, progress=False, roster=tmp / "roster.csv")
    assert code == 0
    return tmp, digests, [f"{w.category.__name__}: {w.message}" for w in caught]


@pytest.mark.slow
def test_the_first_gradebook_write_warns_nothing(graded):
    _, _, caught = graded
    assert caught == []


@pytest.mark.slow
def test_formgrader_lists_every_submission_with_its_manual_question_to_grade(graded, monkeypatch):
    tmp, _, _ = graded
    listed = formgrader_api(tmp / "work", monkeypatch).get_notebook_submissions("ex1", "ex1")
    assert sorted(s["student"] for s in listed) == ["alice", "bob"]  # carol handed nothing in
    assert all(s["needs_manual_grade"] for s in listed)
    names = {s["student"]: (s["first_name"], s["last_name"]) for s in listed}
    assert names == {"alice": ("Alice", "Adams"), "bob": ("Bob", "Brown")}
    found = grades(tmp / "work")
    for student in ("alice", "bob"):
        assert found[(student, MANUAL)] == (None, None, True)
        record = json.loads((tmp / "out" / f"{student}.json").read_text())  # the engine's result
        engine = {f"ex1-{q['id']}-check": q["points"] for q in record["questions"] if q["verdict"] != "manual"}
        assert {gid: found[(student, gid)] for gid in engine} == {gid: (p, None, False) for gid, p in engine.items()}
    assert sum(found[("alice", f"ex1-q{k}-check")][0] for k in range(1, 6)) == 10  # not trivial: full, and 0
    assert sum(found[("bob", f"ex1-q{k}-check")][0] for k in range(1, 6)) == 0


@pytest.mark.slow
def test_a_roster_student_without_a_submission_is_in_the_gradebook(graded):
    from nbgrader.api import Gradebook

    tmp, _, _ = graded
    with Gradebook(f"sqlite:///{tmp / 'work' / 'gradebook.db'}") as gb:
        students = {s.id: (s.first_name, s.last_name, s.email) for s in gb.students}
    assert students == {
        "alice": ("Alice", "Adams", "alice@example.org"),
        "bob": ("Bob", "Brown", None),
        "carol": ("Carol", "Clark", None),
    }


@pytest.mark.slow
def test_formgrader_shows_the_submission_as_submitted_with_the_engines_lines(graded, ex1_solution):
    tmp, digests, _ = graded
    assert {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in digests} == digests  # DIR only read
    assert (tmp / "work/submitted/alice/ex1/ex1.ipynb").read_bytes() == (tmp / "subs/alice/ex1.ipynb").read_bytes()
    shown = json.loads((tmp / "work/autograded/alice/ex1/ex1.ipynb").read_text())
    by_id = {c["metadata"]["nbgrader"]["grade_id"]: c for c in shown["cells"] if "nbgrader" in c["metadata"]}
    for cell in ex1_solution["cells"]:
        gid = cell["metadata"].get("nbgrader", {}).get("grade_id", "")
        if gid.endswith("-answer"):
            assert "".join(by_id[gid]["source"]) == "".join(cell["source"]), gid
            assert by_id[gid]["metadata"]["nbgrader"]["solution"] is True
    assert by_id[MANUAL]["cell_type"] == "markdown" and by_id[MANUAL]["metadata"]["nbgrader"]["grade"] is True
    check = by_id["ex1-q1-check"]["outputs"]
    assert "".join(check[0]["text"]).startswith("Question q1 (rbf_features): 2/2  pass")
    assert "".join(check[-1]["data"]["text/plain"]) == "2.0"


@pytest.mark.slow
def test_hand_grades_survive_a_rerun_which_changes_nothing(graded):
    tmp, _, _ = graded
    work = tmp / "work"
    grade_by_hand(work, "alice", 1.5)
    before = grades(work)
    files = {p: p.read_bytes() for p in work.rglob("*.ipynb")}
    assert (
        grade_folder("ex1", tmp / "subs", tmp / "out", gradebook=work, progress=False, roster=tmp / "roster.csv") == 0
    )
    assert grades(work) == before and before[("alice", MANUAL)] == (None, 1.5, False)
    assert work / "autograded/alice/ex1/ex1.ipynb" in files
    assert {p: p.read_bytes() for p in work.rglob("*.ipynb")} == files


@pytest.mark.slow
def test_a_changed_manual_answer_keeps_its_grade_and_asks_for_a_look(graded, tmp_path):
    tmp, _, _ = graded
    work, subs, out = (tmp_path / name for name in ("work", "subs", "out"))
    for name in ("work", "subs", "out"):  # the other tests' class stays as it was
        shutil.copytree(tmp / name, tmp_path / name)
    grade_by_hand(work, "bob", 0.5)
    write_nb(subs / "bob" / "ex1.ipynb", with_answer(STUB, MANUAL, "A table cannot generalise: each cell is alone."))
    assert grade_folder("ex1", subs, out, gradebook=work, progress=False) == 0
    assert grades(work)[("bob", MANUAL)] == (None, 0.5, True)
    assert grades(work)[("alice", MANUAL)] == grades(tmp / "work")[("alice", MANUAL)]
    shown = json.loads((work / "autograded/bob/ex1/ex1.ipynb").read_text())
    assert any("each cell is alone" in "".join(c["source"]) for c in shown["cells"])


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("id,first_name,surname\nalice,Alice,Adams\n", "(unknown: surname) (missing: last_name)"),
        (
            "id,first_name,last_name\nalice,Alice,Adams\nbob,Bob,Brown\nalice,Alicia,Adams\n",
            "line 4: id 'alice' again (first on line 2)",
        ),
        ("id,first_name,last_name\nalice,Alice\n", "line 2: 2 fields where the header names 3"),
        ("id,first_name,last_name\n,Alice,Adams\n", "line 2: no id"),
    ],
)
def test_a_bad_roster_says_what_is_wrong_and_where(tmp_path, text, fragment):
    (tmp_path / "roster.csv").write_text(text)
    with pytest.raises(RosterError) as info:
        read_roster(tmp_path / "roster.csv")
    assert fragment in str(info.value)


def test_a_roster_from_a_spreadsheet_reads_in_any_column_order(tmp_path):
    (tmp_path / "roster.csv").write_text(
        "\ufeffemail,last_name,id,first_name\r\n,Adams,alice,Alice\r\n", encoding="utf-8"
    )
    assert read_roster(tmp_path / "roster.csv") == {
        "alice": {"email": None, "last_name": "Adams", "first_name": "Alice"}
    }


def test_a_submitter_missing_from_the_roster_stops_the_command_by_name(tmp_path):
    for student in ("alice", "dave", "erin"):
        write_nb(tmp_path / "subs" / student / "ex1.ipynb", copy.deepcopy(STUB))
    (tmp_path / "roster.csv").write_text(ROSTER)
    out = rlcourse_cli(
        "grade",
        "ex1",
        str(tmp_path / "subs"),
        "--out",
        str(tmp_path / "out"),
        "--gradebook",
        str(tmp_path / "work"),
        "--roster",
        str(tmp_path / "roster.csv"),
    )
    assert out.returncode == 2, out.stdout + out.stderr
    assert "has no line for 2 student(s) with a submission: dave, erin" in out.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "work").exists()  # nothing graded, nothing made
    alone = rlcourse_cli(
        "grade", "ex1", str(tmp_path / "subs"), "--out", str(tmp_path / "out"), "--roster", str(tmp_path / "roster.csv")
    )
    assert alone.returncode == 2 and "pass --gradebook WORK too" in alone.stderr
