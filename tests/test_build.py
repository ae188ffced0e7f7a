"""Builds: exercises/ is current and deterministic; committed notebooks carry no outputs; the student
release's parts (its folder, its manifest, its public checks and the recorded answers its stubs give in the
checker only). The bundle as a whole: tests/test_release.py."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

from conftest import ROOT, rlcourse_cli

from rlcourse.notebooks import has_outputs


def test_committed_exercises_are_current():
    out = rlcourse_cli("build", "exercises", "--check")
    assert out.returncode == 0, out.stdout + out.stderr


def test_generate_twice_is_byte_identical(tmp_path, course):
    from rlcourse.build import generate

    first = generate(course, "ex1", tmp_path / "a").read_bytes()
    assert generate(course, "ex1", tmp_path / "b").read_bytes() == first


def test_committed_notebooks_have_no_outputs():
    tracked = subprocess.run(["git", "ls-files", "*.ipynb"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    assert tracked, "no notebooks tracked"
    dirty = [p for p in tracked if has_outputs(json.loads((ROOT / p).read_text()))]
    assert dirty == [], f"clear the outputs of {dirty} (jupyter nbconvert --clear-output --inplace)"


def test_release_refuses_a_folder_it_did_not_make(tmp_path):
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "chapter1.tex").write_text("months of work")
    out = rlcourse_cli("build", "release", "--out", str(mine), "--exercises", "ex1")
    assert out.returncode != 0 and "was not made by `rlcourse build release`" in out.stderr
    assert "--force" in out.stderr and (mine / "chapter1.tex").read_text() == "months of work"


def test_release_replaces_its_own_bundle_or_a_forced_folder(tmp_path):
    from rlcourse.build import MARKER, prepare_out

    ours, forced = tmp_path / "ours", tmp_path / "forced"
    for folder in (ours, forced):
        folder.mkdir()
        (folder / "old").write_text("x")
    (ours / MARKER).write_text("{}")
    prepare_out(ours, force=False)
    prepare_out(forced, force=True)
    assert list(ours.iterdir()) == [] and list(forced.iterdir()) == []


def test_the_public_checks_load_the_recorded_answers_first():
    from rlcourse.build import RECORDED_PROLOGUE, _with_prologue

    source = '"""Doc."""\nfrom __future__ import annotations\n\nimport numpy as np\n'
    out = _with_prologue(source)
    assert out.startswith('"""Doc."""\nfrom __future__ import annotations\n' + RECORDED_PROLOGUE)
    assert out.endswith("\nimport numpy as np\n")
    compile(out, "public.py", "exec")


def test_a_release_of_some_exercises_has_a_manifest_of_those(tmp_path, course):
    from rlcourse.build import _manifest_for
    from rlcourse.course import load

    (tmp_path / "course.toml").write_text(_manifest_for(course, ["ex1", "ex5"]))
    released = load(tmp_path, check_notebooks=False)
    assert [ex.id for ex in released.exercises] == ["ex1", "ex5"]
    assert released.exercise("ex5") == course.exercise("ex5") and len(released.lectures) == len(course.lectures)


RECORDING = """
import json, os, sys
import numpy as np
sys.path.insert(0, {library!r})
import rlcourse
assert rlcourse.__file__.startswith({library!r})
from rlcourse.input_space.features import rbf_features
from rlcourse.studentlib import InstructorOnly, use_recorded_answers
s, c, w = np.array([0.1, 0.02]), np.array([[0.0, 0.0], [0.5, 0.01]]), np.array([0.3, 0.02])
try:
    rbf_features(s, c, w)
except NotImplementedError as exc:
    print("before loading:", exc)
use_recorded_answers({table!r})
print("recorded:", json.dumps(rbf_features(s, c, w).tolist()))
try:
    rbf_features(s + 1, c, w)
except InstructorOnly as exc:
    print("other inputs:", exc)
pid = os.fork()
if pid == 0:
    try:
        rbf_features(s, c, w)
    except NotImplementedError as exc:
        print("forked:", exc, flush=True)
    os._exit(0)
os.waitpid(pid, 0)
"""


def test_stripped_references_answer_recorded_calls_in_the_checker_only(tmp_path, course):
    """The bundle's stubs: the reference's recorded value in the checker that loaded the table, a clear
    'instructor only' for other inputs, NotImplementedError before loading and in any other process."""
    import numpy as np

    from rlcourse.input_space.features import rbf_features
    from rlcourse.studentlib import CallRecorder, withheld, write_library

    s, c, w = np.array([0.1, 0.02]), np.array([[0.0, 0.0], [0.5, 0.01]]), np.array([0.3, 0.02])
    with CallRecorder(withheld(course)) as recorder:
        want = rbf_features(s, c, w)
    assert recorder.failed == 0 and len(recorder.table) == 2  # rbf_features and the twin it calls
    table = tmp_path / "recorded.json"
    table.write_text(json.dumps(recorder.table))
    library = write_library(tmp_path / "lib", withheld(course), answering=True)
    proc = subprocess.run(
        [sys.executable, "-c", RECORDING.format(library=str(library), table=str(table))],
        cwd="/",
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    lines = dict(line.split(": ", 1) for line in proc.stdout.splitlines())
    assert lines["before loading"] == "rbf_features is an exercise answer (ex1 q1): it is not in the student library"
    assert np.array_equal(json.loads(lines["recorded"]), want)
    assert "can only be decided by the instructor's grader" in lines["other inputs"]
    assert lines["forked"] == lines["before loading"]


def test_a_reference_that_changes_its_argument_is_replayed_with_the_change(tmp_path, monkeypatch):
    import numpy as np

    from rlcourse import studentlib

    item = studentlib.Withheld("tests.test_build", "_in_place", "ex9", "q1")
    recorder = studentlib.CallRecorder([])
    recorder.codes[_in_place.__code__] = item.target
    with recorder:
        _in_place(np.zeros(3), 2.0)
    assert len(recorder.table) == 1
    (tmp_path / "recorded.json").write_text(json.dumps(recorder.table))
    monkeypatch.setattr(studentlib, "_TABLE", {})
    monkeypatch.setattr(studentlib, "_CHECKER_PID", [])
    studentlib.use_recorded_answers(tmp_path / "recorded.json")
    b = np.zeros(3)
    assert studentlib.recorded_answer(item.target, item.message, {"a": b, "value": 2.0}) is None
    assert b.tolist() == [2.0, 2.0, 2.0]


def _in_place(a, value):
    a[:] = value


def test_calls_an_answer_cannot_stand_in_for_are_left_to_the_instructor():
    """A Generator (its draws), an exception, a list changed in place: replaying a value would not redo them."""
    import numpy as np

    from rlcourse import studentlib

    recorder = studentlib.CallRecorder([])
    for fn in (_draws, _raises, _appends):
        recorder.codes[fn.__code__] = f"tests.test_build:{fn.__name__}"
    with recorder:
        _draws(np.random.default_rng(0))
        try:
            _raises(1.0)
        except ValueError:
            pass
        _appends([1.0])
    assert recorder.table == {} and recorder.unplain == 3 and recorder.failed == 0


def test_a_module_level_function_argument_is_recorded_by_name_and_a_closure_is_not():
    from rlcourse import studentlib

    recorder = studentlib.CallRecorder([])
    recorder.codes[_apply.__code__] = "tests.test_build:_apply"
    offset = 1.0
    with recorder:
        _apply(_double, 3.0)
        _apply(lambda x: x + offset, 3.0)
    ((key, entry),) = recorder.table.items()
    assert key == studentlib.call_key("tests.test_build:_apply", {"fn": _double, "x": 3.0}) and recorder.unplain == 1


def _apply(fn, x):
    return fn(x)


def _draws(rng):
    return float(rng.random())


def _raises(x):
    raise ValueError(x)


def _appends(items):
    items.append(2.0)


def test_nested_calls_are_recorded_within_a_budget_per_check_and_the_checks_own_calls_always():
    """A learning loop in library code can call a reference 100 000 times (ex3: 810 MB of answers): past a
    check's budget its nested calls are dropped; its own calls, and other checks' nested calls, stay."""
    from rlcourse import studentlib
    from rlcourse.grading.wire import from_plain

    library_code = eval(compile("lambda fn, *args: fn(*args)", "<library code>", "eval"))
    checks = {"library_code": library_code, "_double": _double}
    exec(
        compile(
            textwrap.dedent("""
        def small_check():
            library_code(_double, 1.0)

        def learning_check():
            library_code(_double, 1.0)            # small_check's call again: answered already
            _double(2.0)                          # the check's own call
            for x in range(3, 50):
                library_code(_double, float(x))   # nested: kept until they outgrow 200 bytes
        """),
            "<public checks>",
            "exec",
        ),
        checks,
    )
    small_check, learning_check = checks["small_check"], checks["learning_check"]
    recorder = studentlib.CallRecorder([], callers={"<public checks>"}, budget=200)
    recorder.codes[_double.__code__] = "tests.test_build:_double"
    with recorder:
        small_check()
        learning_check()
    values = sorted(from_plain(studentlib._unjsonable(e["value"])) for e in recorder.table.values())
    assert values == [2.0, 4.0] and recorder.dropped > 0 and len(recorder.closed) == 1 and recorder.failed == 0


def _double(x):
    return 2 * x


def test_the_student_readme_hides_nbgrader_validate_button():
    # Validate runs in a kernel without the course's checks: it would report partial credit for any notebook
    from rlcourse.build import STUDENT_README

    assert "labextension disable --level=sys_prefix @jupyter/nbgrader:validate-assignment" in STUDENT_README
    assert "labextension lock --level=sys_prefix @jupyter/nbgrader:validate-assignment" in STUDENT_README
