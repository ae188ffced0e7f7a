"""The grading engine against the bad inputs a class produces: each costs its own question only."""

from __future__ import annotations

import hashlib

import pytest
from conftest import ROOT, with_answer, write_nb

from rlcourse.course import load
from rlcourse.grading.engine import grade_notebook
from rlcourse.grading.notebook import NotebookError

Q1_OK = """def rbf_features(states, centers, widths):
    states = np.asarray(states, dtype=float)
    return np.exp(-0.5 * np.sum(((states[..., None, :] - centers) / widths) ** 2, axis=-1))"""


def grade(root, nb_path, questions, hidden=False):
    return {
        q.id: q for q in grade_notebook("ex1", nb_path, hidden=hidden, questions=questions, course=load(root)).questions
    }


def test_solution_full_marks_with_hidden_checks(course):
    result = grade_notebook("ex1", ROOT / "solutions/ex1/ex1.ipynb", hidden=True, course=course, jobs=2)
    assert result.score == result.max_score == 10
    assert [q.verdict for q in result.questions] == ["pass"] * 5 + ["manual"]


def test_stub_scores_zero_with_not_implemented_messages(course):
    result = grade_notebook("ex1", ROOT / "exercises/ex1/ex1.ipynb", course=course, questions=["q1", "q4"])
    assert result.score == 0
    for q in result.questions:
        assert q.verdict == "error" and "not implemented yet" in q.message


def test_renamed_function_is_an_error_for_its_question_only(tmp_path, ex1_solution):
    nb = with_answer(ex1_solution, "ex1-q1-answer", Q1_OK.replace("def rbf_features", "def rbf_feature"))
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", nb), ["q1", "q2"])
    assert got["q1"].verdict == "error" and got["q1"].points == 0
    assert (
        "rbf_features is not defined: the answer cell ex1-q1-answer defines rbf_feature instead; hint: keep "
        "the name the exercise gives"
    ) in got["q1"].message
    assert got["q2"].verdict == "pass" and got["q2"].points == 1


def test_exception_traceback_is_trimmed_to_student_code(tmp_path, ex1_solution):
    src = Q1_OK.replace(
        "states = np.asarray(states, dtype=float)",
        "states = np.asarray(states)\n    return states + centers  # broadcasting bug",
    )
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", with_answer(ex1_solution, "ex1-q1-answer", src)), ["q1"])
    q1 = got["q1"]
    assert q1.verdict == "error" and q1.points == 0
    assert "ValueError" in q1.message and "broadcast" in q1.message
    assert '<cell ex1-q1-answer>", line 3, in rbf_features' in q1.traceback
    assert "rlcourse" not in q1.traceback and "worker.py" not in q1.traceback


def test_syntax_error_names_the_cell(tmp_path, ex1_solution):
    nb = with_answer(ex1_solution, "ex1-q2-answer", "def q_values(weights, phi)\n    return 1")
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", nb), ["q1", "q2"])
    assert got["q2"].verdict == "error"
    assert (
        "q_values is not defined: the answer cell ex1-q2-answer did not run: SyntaxError: expected ':' at "
        "line 1, column 27"
    ) in got["q2"].message
    assert got["q1"].verdict == "pass"


def test_a_deleted_answer_cell_is_named(tmp_path, ex1_solution):
    nb = dict(
        ex1_solution,
        cells=[
            c
            for c in ex1_solution["cells"]
            if c.get("metadata", {}).get("nbgrader", {}).get("grade_id") != "ex1-q2-answer"
        ],
    )
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", nb), ["q2"])
    assert got["q2"].points == 0
    assert "q_values is not defined: your notebook has no answer cell ex1-q2-answer" in got["q2"].message


def test_infinite_loop_times_out_and_others_are_graded(short_course, tmp_path, ex1_solution):
    nb = with_answer(ex1_solution, "ex1-q2-answer", "def q_values(weights, phi):\n    while True:\n        pass")
    got = grade(short_course, write_nb(tmp_path / "ex1.ipynb", nb), ["q1", "q2"])
    assert got["q2"].verdict == "timeout" and got["q2"].points == 0
    assert "time limit of 4 s" in got["q2"].message
    assert got["q1"].verdict == "pass"


def test_huge_allocation_is_a_memory_verdict(tmp_path, ex1_solution):
    nb = with_answer(
        ex1_solution,
        "ex1-q2-answer",
        "def q_values(weights, phi):\n    big = np.ones((30, 1024, 1024, 1024), dtype=np.uint8)\n    return big.sum()",
    )
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", nb), ["q1", "q2"])
    assert got["q2"].verdict == "memory" and got["q2"].points == 0
    assert got["q1"].verdict == "pass"


def test_a_million_printed_lines_are_truncated_and_grading_goes_on(tmp_path, ex1_solution):
    src = Q1_OK.replace(
        "    states = np.asarray", "    for i in range(1_000_000):\n        print(i)\n    states = np.asarray"
    )
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", with_answer(ex1_solution, "ex1-q1-answer", src)), ["q1"])
    assert got["q1"].verdict == "pass" and got["q1"].points == 2


def test_submission_is_byte_identical_after_grading(tmp_path, ex1_solution):
    path = write_nb(tmp_path / "ex1.ipynb", ex1_solution)
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    grade(ROOT, path, ["q1", "q4"], hidden=True)
    assert hashlib.sha256(path.read_bytes()).hexdigest() == before


@pytest.mark.parametrize(
    "content, fragment",
    [
        (None, "there is no notebook"),
        (b"", "is empty"),
        (b"{not json", "not JSON"),
        (b'{"a": 1}', "not a Jupyter notebook"),
    ],
)
def test_notebooks_that_cannot_be_graded(tmp_path, content, fragment):
    path = tmp_path / "ex1.ipynb"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(NotebookError, match=fragment):
        grade(ROOT, path, ["q1"])


def test_another_exercises_notebook_is_refused(tmp_path, ex1_solution):
    nb = dict(ex1_solution, metadata={"rlcourse": {"exercise": "ex2"}})
    with pytest.raises(NotebookError, match="notebook of ex2, not ex1"):
        grade(ROOT, write_nb(tmp_path / "ex1.ipynb", nb), ["q1"])


def test_returning_a_trick_object_is_an_error_not_a_pass(tmp_path, ex1_solution):
    src = (
        "class Anything:\n    def __eq__(self, other):\n        return True\n\n"
        "def q_values(weights, phi):\n    return Anything()"
    )
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", with_answer(ex1_solution, "ex1-q2-answer", src)), ["q2"])
    assert got["q2"].points == 0 and got["q2"].verdict == "error"
    assert "Anything" in got["q2"].message


def test_calling_the_course_reference_does_not_answer(tmp_path, ex1_solution):
    src = "from rlcourse.input_space.features import rbf_features"
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", with_answer(ex1_solution, "ex1-q1-answer", src)), ["q1"])
    assert got["q1"].points == 0 and "is an exercise answer (ex1 q1)" in got["q1"].message


def test_the_hidden_checks_are_not_there(tmp_path, ex1_solution):
    src = (
        "def q_values(weights, phi):\n"
        f"    open({str(ROOT / 'autograder/ex1/hidden.py')!r}).read()\n    return phi @ weights.T"
    )
    got = grade(ROOT, write_nb(tmp_path / "ex1.ipynb", with_answer(ex1_solution, "ex1-q2-answer", src)), ["q2"])
    assert got["q2"].points == 0 and "No such file or directory" in got["q2"].message


# ---------------------------------------------------------------- loading checks: a fresh list per call

SLOW_PUBLIC = """import time
from rlcourse.grading.checks import check

for i in range(4):
    @check("q1", f"public {i}")
    def one(student):
        pass
    time.sleep(0.005)  # a slow module: loads in other threads run in between
"""
HIDDEN_WITH_HELPERS = """import time
from rlcourse.grading.checks import check, public_checks

assert public_checks().__name__.endswith(".public")  # the public module's helpers, loaded once, not by path

@check("q1", "hidden 0")
def hidden(student):
    pass
"""


def _exercise_with_checks(root, public: str, hidden: str = ""):
    from rlcourse.course import Exercise, Question

    folder = root / "autograder" / "exT"
    folder.mkdir(parents=True)
    (folder / "public.py").write_text(public)
    if hidden:
        (folder / "hidden.py").write_text(hidden)
    return Exercise("exT", "", 0, "exT.ipynb", (Question("q1", 1.0, functions=("f",)),), root=root)


def _signature(found) -> list[tuple]:
    return [(c.question, c.name, c.weight, c.hidden) for c in found]


def _load_in_threads(exercise, hidden: bool, threads: int = 6, rounds: int = 3) -> list[list]:
    import threading
    from concurrent.futures import ThreadPoolExecutor

    from rlcourse.grading.engine import load_checks

    start = threading.Barrier(threads)

    def many(_):
        start.wait()
        return [load_checks(exercise, hidden) for _ in range(rounds)]

    with ThreadPoolExecutor(threads) as pool:
        return [found for per_thread in pool.map(many, range(threads)) for found in per_thread]


def test_loads_in_parallel_threads_each_get_exactly_their_own_checks(tmp_path):
    exercise = _exercise_with_checks(tmp_path, SLOW_PUBLIC, HIDDEN_WITH_HELPERS)
    expected = [("q1", f"public {i}", 1.0, False) for i in range(4)] + [("q1", "hidden 0", 1.0, True)]
    loads = _load_in_threads(exercise, hidden=True)
    assert [_signature(found) for found in loads] == [expected] * len(loads)
    functions = [c.fn for found in loads for c in found]
    assert len({id(f) for f in functions}) == len(functions)  # every load executes the modules afresh


def test_ex1_checks_loaded_in_threads_are_the_ones_loaded_alone(course):
    from rlcourse.grading.engine import load_checks

    ex = course.exercise("ex1")
    alone = _signature(load_checks(ex, hidden=True))
    assert len(alone) == len(set(alone)) > 0
    assert all(_signature(found) == alone for found in _load_in_threads(ex, hidden=True, threads=4, rounds=2))


def test_a_check_declared_twice_or_outside_a_load_is_refused(tmp_path):
    from rlcourse.grading.checks import check
    from rlcourse.grading.engine import load_checks

    twice = SLOW_PUBLIC.replace('f"public {i}"', '"same name"')
    with pytest.raises(RuntimeError, match="declares the check 'same name' of q1 twice"):
        load_checks(_exercise_with_checks(tmp_path, twice), hidden=False)
    with pytest.raises(RuntimeError, match="declared only while rlcourse loads a check module"):
        check("q1", "stray")(lambda student: None)


def test_a_check_only_the_instructor_can_decide_counts_neither_way():
    # the student bundle's preview: a public check whose reference call has no recorded answer
    from rlcourse.grading.checks import Check
    from rlcourse.grading.engine import grade_question
    from rlcourse.grading.notebook import answer_cells, read_notebook, setup_cells
    from rlcourse.studentlib import InstructorOnly, student_library

    def decided(student):
        assert student.q_values([[1.0, 0.0]], [1.0, 2.0]) is not None

    def undecidable(student):
        raise InstructorOnly("this check can only be decided by the instructor's grader")

    course = load(ROOT)
    ex = course.exercise("ex1")
    nb = read_notebook(ex.source)
    result = grade_question(
        course,
        ex,
        ex.question("q2"),
        answer_cells(nb, "ex1"),
        setup_cells(nb, "ex1"),
        [Check("q2", "decided", decided), Check("q2", "needs the grader", undecidable)],
        str(student_library(course)),
    )
    assert result.points == result.max_points and result.verdict == "instructor"
    assert "instructor's grader" in result.message


def test_parsing_in_many_threads_at_once_while_finalizers_run():
    # CI failed with "SystemError: AST constructor recursion depth mismatch" when questions graded in pool
    # threads parsed set-up cells at once: CPython 3.11 keeps the AST converter's depth in shared state, and a
    # finalizer run by the garbage collector mid-conversion lets another thread parse (raw ast.parse fails here)
    import threading

    from rlcourse.grading.notebook import parse_python

    source = (ROOT / "rlcourse" / "grading" / "engine.py").read_text()
    errors: list[Exception] = []

    class Cyclic:
        def __del__(self):
            sum(range(50))

    def parse_while_collecting():
        for _ in range(100):
            try:
                parse_python(source)
            except SystemError as err:
                errors.append(err)
                return
            for item in [Cyclic() for _ in range(20)]:
                item.me = item

    threads = [threading.Thread(target=parse_while_collecting) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
