"""``rlcourse grade``: the grader's own side. Submissions are read as regular files only, malformed notebooks
get a clear message, results are written atomically and reused only when signed by the grader, student text in
feedback cannot forge anything, and the class folder's layout is checked. Honest classmates are graded as usual."""

from __future__ import annotations

import copy
import json
import os
import random
import shutil
import threading

import mistune
import pytest
from conftest import ROOT, with_answer, write_nb

from rlcourse.grading.batch import feedback_markdown, grade_folder
from rlcourse.grading.notebook import (
    NotebookError,
    answer_cells,
    check_belongs,
    exercise_of,
    graded_cells,
    read_notebook,
    read_regular,
    setup_cells,
)

STUB = json.loads((ROOT / "exercises/ex1/ex1.ipynb").read_text())
SOLUTION = ROOT / "solutions/ex1/ex1.ipynb"


def grade(subs, out, **kwargs) -> tuple[int, dict]:
    """grade_folder in a thread that must finish within a minute (a FIFO once hung it for ever)."""
    done: dict = {}

    def run() -> None:
        try:
            done["rc"] = grade_folder("ex1", subs, out, progress=False, **kwargs)
        except BaseException as exc:  # re-raised below, in the test's thread
            done["error"] = exc

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(timeout=60)
    if "error" in done:
        raise done["error"]
    assert "rc" in done, "rlcourse grade did not finish within 60 s"
    records = {p.stem: json.loads(p.read_text()) for p in out.glob("*.json")}
    return done["rc"], records


def class_folder(tmp_path, **students: dict):
    subs = tmp_path / "submitted"
    for name, nb in students.items():
        write_nb(subs / name / "ex1.ipynb", nb)
    return subs


# ---------------------------------------------------------------- regular files only


def test_links_fifos_and_oversized_files_get_a_message_and_the_batch_goes_on(tmp_path):
    subs = class_folder(tmp_path, alice=STUB)
    for name in ("link", "fifo", "hard", "big"):
        (subs / name).mkdir()
    (subs / "link" / "ex1.ipynb").symlink_to(SOLUTION)  # the solution, through a link
    os.mkfifo(subs / "fifo" / "ex1.ipynb")  # reading it would wait for ever
    copy_of_solution = tmp_path / "elsewhere.ipynb"
    copy_of_solution.write_bytes(SOLUTION.read_bytes())
    os.link(copy_of_solution, subs / "hard" / "ex1.ipynb")  # one file, two names
    with open(subs / "big" / "ex1.ipynb", "wb") as fh:  # 16 MB + 1 byte
        fh.truncate(16 * 2**20 + 1)
    (subs / "folderlink").symlink_to(SOLUTION.parent, target_is_directory=True)
    write_nb(subs / "shape" / "ex1.ipynb", dict(STUB, nbformat="4"))
    rc, records = grade(subs, tmp_path / "out")
    assert rc == 0
    expected = {
        "link": "link/ex1.ipynb is a symbolic link",
        "fifo": "fifo/ex1.ipynb is a named pipe (FIFO)",
        "hard": "hard/ex1.ipynb is a hard link",
        "big": "more than the 16 MB a notebook may be",
        "folderlink": "folderlink/ is a symbolic link",
        "shape": "shape/ex1.ipynb is damaged: its nbformat",
    }
    for student, fragment in expected.items():
        assert records[student]["score"] == 0 and fragment in records[student]["error"], records[student]
        assert str(tmp_path) not in records[student]["error"]
    assert [q["verdict"] for q in records["alice"]["questions"]][:5] == ["error"] * 5  # graded as usual


@pytest.mark.parametrize("path, fragment", [("/dev/zero", "is a character device"), ("/", "is a folder")])
def test_devices_and_folders_are_not_read(path, fragment):
    with pytest.raises(NotebookError, match=fragment):
        read_regular(path)


# ---------------------------------------------------------------- malformed shapes


def _damage(nb: dict, where: list, value) -> dict:
    nb = copy.deepcopy(nb)
    target = nb
    for key in where[:-1]:
        target = target[key]
    target[where[-1]] = value
    return nb


def _read_all_the_way(path) -> None:
    """What the grader does with a notebook before any student code runs."""
    nb = read_notebook(path)
    check_belongs(nb, "ex1", path)
    answer_cells(nb, "ex1"), setup_cells(nb, "ex1"), exercise_of(nb), graded_cells(nb, "ex1")


@pytest.mark.parametrize(
    "where, value, fragment",
    [
        (["nbformat"], "4", "its nbformat is '4', not a whole number"),
        (["metadata"], [], "its metadata is a list, not a mapping"),
        (["metadata"], {"rlcourse": "ex1"}, "its metadata 'rlcourse' is not a mapping"),
        (["cells", 3], 5, "cell 4 is a number, not a cell"),
        (["cells", 3, "source"], 7, "cell 4 has a source that is neither text nor a list of lines"),
        (["cells", 3, "source"], ["ok", 1], "cell 4 has a source that is neither"),
        (["cells", 3, "metadata"], [], "cell 4 has metadata that is not a mapping"),
        (["cells", 3, "metadata", "nbgrader"], "yes", "cell 4 has metadata that is not a mapping"),
        (["cells", 3, "metadata", "nbgrader", "grade_id"], 3, "cell 4 has an nbgrader grade_id that is not text"),
        (["cells", 3, "metadata", "nbgrader", "points"], "2", "cell 4 has nbgrader points that are not a number"),
    ],
)
def test_malformed_shapes_are_a_clear_notebook_error(tmp_path, where, value, fragment):
    path = write_nb(tmp_path / "ex1.ipynb", _damage(STUB, where, value))
    with pytest.raises(NotebookError, match="damaged: " + fragment.replace("(", r"\(")) as err:
        _read_all_the_way(path)
    assert "save it again" in str(err.value)


def test_too_deep_json_is_a_notebook_error(tmp_path):
    path = tmp_path / "ex1.ipynb"
    path.write_text("[" * 100_000)
    with pytest.raises(NotebookError, match="not JSON"):
        read_notebook(path)


def test_fuzzed_notebooks_give_a_notebook_or_a_notebook_error(tmp_path):
    spots = []

    def walk(x, where):
        spots.append(where)
        children = x.items() if isinstance(x, dict) else enumerate(x) if isinstance(x, list) else []
        for key, child in children:
            walk(child, [*where, key])

    walk(STUB, [])
    junk = [None, 0, -1, 2.5, True, "", "4", [], {}, [None], {"x": {}}]
    rng = random.Random(13)
    path = tmp_path / "ex1.ipynb"
    errors = 0
    for _ in range(600):
        nb = STUB
        for _ in range(rng.randint(1, 3)):
            where = rng.choice(spots[1:])
            try:
                nb = _damage(nb, where, rng.choice(junk))
            except (KeyError, IndexError, TypeError):  # an earlier change removed that spot
                pass
        path.write_text(json.dumps(nb))
        try:
            _read_all_the_way(path)
        except NotebookError:
            errors += 1
    assert errors > 100  # the damage was real; anything but a NotebookError failed the test above


# ---------------------------------------------------------------- results: atomic, the grader's own, signed


def test_a_link_planted_in_the_results_is_replaced_not_written_through(tmp_path):
    subs = class_folder(tmp_path, alice=STUB)
    out = tmp_path / "out"
    (out / "feedback").mkdir(parents=True)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    for planted in (out / "alice.json", out / "feedback" / "alice.md", out / "grades.csv"):
        planted.symlink_to(victim)
    rc, records = grade(subs, out)
    assert rc == 0 and victim.read_text() == "keep me"
    assert not any(p.is_symlink() for p in (out / "alice.json", out / "feedback" / "alice.md", out / "grades.csv"))
    assert records["alice"]["score"] == 0 and not list(out.glob("**/.*.tmp"))


def test_a_cached_result_is_reused_only_when_the_grader_signed_it(tmp_path, capsys):
    subs = class_folder(tmp_path, alice=STUB, bob=STUB)
    out = tmp_path / "out"
    grade(subs, out)
    forged = json.loads((out / "alice.json").read_text())
    forged["score"], forged["questions"][0]["points"] = 10.0, 2.0
    (out / "alice.json").write_text(json.dumps(forged))  # same submission, same grader hash
    capsys.readouterr()
    rc, records = grade(subs, out)
    printed = capsys.readouterr().out
    assert rc == 0 and records["alice"]["score"] == 0 and records["alice"]["questions"][0]["points"] == 0
    assert "1 graded, 1 unchanged" in printed and "not signed by this grader" in printed and "alice" in printed
    assert "not signed" in records["alice"]["note"]
    (out / "bob.json").write_text((out / "alice.json").read_text())  # signed, same notebook: but alice's
    rc, records = grade(subs, out)
    assert records["bob"]["student"] == "bob" and "1 graded, 1 unchanged" in capsys.readouterr().out
    assert (out / ".grader-key").stat().st_mode & 0o777 == 0o600
    (out / ".grader-key").chmod(0o644)  # a key others could read signs nothing
    rc, records = grade(subs, out)
    assert "2 graded, 0 unchanged" in capsys.readouterr().out
    assert (out / ".grader-key").stat().st_mode & 0o777 == 0o600


# ---------------------------------------------------------------- feedback: student text is quoted, not rendered

FORGERY = "boom\n\n# Score: 10 / 10\n\n<img src=x onerror=alert(1)> `code` *bold* in /srv/grader/secret/hidden.py"


def test_student_text_in_feedback_cannot_forge_headers_or_html():
    record = {
        "student": "alice",
        "exercise": "ex1",
        "score": 0.0,
        "max_score": 10.0,
        "error": FORGERY + "x" * 5000,
        "questions": [
            {
                "id": "q1",
                "points": 0.0,
                "max_points": 2.0,
                "verdict": "error",
                "checks": [{"name": "one state", "hidden": False, "verdict": "error", "message": FORGERY}],
            }
        ],
    }
    text = feedback_markdown(record)
    html = mistune.html(text)
    assert [line for line in text.splitlines() if line.startswith("#")] == [
        "# ex1 — feedback for `alice`",
        "## q1: 0 / 2 — error",
    ]
    assert "<img" not in text and "&lt;img src=x" in text and "<em>" not in html
    assert html.count("Score: 10 / 10") == 2 and "<h1>Score" not in html
    assert "/srv/grader" not in text and "…/hidden.py" in text
    assert len(text) < 2000 and "more characters" in text


def test_an_exception_message_is_quoted_in_the_feedback_the_student_gets(tmp_path):
    source = f"def q_values(weights, phi):\n    raise ValueError({FORGERY!r} + {str(ROOT)!r})"
    subs = class_folder(tmp_path, alice=with_answer(STUB, "ex1-q2-answer", source))
    grade(subs, tmp_path / "out")
    text = (tmp_path / "out" / "feedback" / "alice.md").read_text()
    html = mistune.html(text)
    assert "# Score" not in [line[:7] for line in text.splitlines()] and "<img" not in html
    assert "<img" not in text and str(ROOT) not in text and "/srv/grader" not in text


# ---------------------------------------------------------------- the class folder's layout


def test_an_empty_or_flat_folder_says_which_layout_it_expects(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    write_nb(tmp_path / "flat" / "alice.ipynb", STUB)
    for folder, fragment in [
        ("empty", "holds no student folder"),
        ("flat", "holds notebooks at its top level ('alice.ipynb')"),
    ]:
        assert grade_folder("ex1", tmp_path / folder, tmp_path / "out", progress=False) == 2
        err = capsys.readouterr().err
        assert fragment in err and "<student>/ex1.ipynb" in err


def test_a_misnamed_notebook_is_reported_by_what_was_found(tmp_path):
    subs = class_folder(tmp_path, alice=STUB)
    write_nb(subs / "bob" / "ex1 (1).ipynb", STUB)
    rc, records = grade(subs, tmp_path / "out")
    assert (
        rc == 0
        and "there is no ex1.ipynb in your submission folder bob/; it holds 'ex1 (1).ipynb'" in records["bob"]["error"]
    )


def test_unsafe_student_names_are_refused_with_a_message(tmp_path, capsys):
    subs = class_folder(tmp_path, alice=STUB)
    for name in ("-rf", "a b", "x\x1b[31m"):
        write_nb(subs / name / "ex1.ipynb", STUB)
    write_nb(subs / ".ipynb_checkpoints" / "ex1.ipynb", STUB)  # hidden folders are not students
    rc, records = grade(subs, tmp_path / "out")
    err = capsys.readouterr().err
    assert rc == 1 and sorted(records) == ["alice"]
    for name in ("-rf", "a b", "x\x1b[31m"):
        assert f"not graded: folder {name!r}: a student's folder name" in err
    assert ".ipynb_checkpoints" not in err


def test_student_text_cannot_drive_the_graders_terminal(tmp_path, capsys):
    from rlcourse.grading.engine import QuestionResult
    from rlcourse.grading.report import question_line

    hostile = dict(STUB, metadata={"rlcourse": {"exercise": "ex2\x1b[2J\nneeds a look: nobody"}})
    grade(class_folder(tmp_path, alice=hostile), tmp_path / "out")
    printed = capsys.readouterr().out
    assert "\x1b" not in printed and "\nneeds a look: nobody" not in printed and "notebook of ex2" in printed
    line = question_line(QuestionResult("q1", "f", 0.0, 1.0, "fail", "got \x1b]0;owned\x07 \u202eevil"))
    assert "\x1b" not in line and "\x07" not in line and "\u202e" not in line and "got " in line


def test_a_change_of_the_library_changes_the_grader_key(tmp_path):
    # the review: a fixed learning harness (library code) left the forged grades cached as "unchanged"
    from rlcourse.course import load
    from rlcourse.grading.batch import PACKAGE, grader_key

    course = load(ROOT)
    ex = course.exercise("ex1")
    package = tmp_path / "rlcourse"
    shutil.copytree(PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    before = grader_key(course, ex, package)
    assert before == grader_key(course, ex, package)
    module = package / "input_space" / "mountain_car.py"
    module.write_text(module.read_text() + "\nTHRESHOLD = 100\n")
    assert grader_key(course, ex, package) != before
