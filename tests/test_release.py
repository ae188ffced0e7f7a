"""The student bundle (`rlcourse build release`): no answer in any form, executed lectures, and `rlcourse check`
from the bundle alone grades with the public checks (the stripped references answer from recorded calls)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, rlcourse_cli, with_answer, write_nb
from test_studentlib import answer_lines

from rlcourse.course import load
from rlcourse.notebooks import has_outputs

pytestmark = pytest.mark.slow
RELEASED = ["ex1"]  # recording every exercise's public checks takes minutes (learning checks); ex1 shows all parts


@pytest.fixture(scope="module")
def executed_lectures(tmp_path_factory) -> Path:
    """build/lectures/ when it is current (`rlcourse build lectures`), else the lectures executed now (~5 min)."""
    from rlcourse.build import executed_lectures as found

    course = load(ROOT, check_notebooks=False)
    if all(found(course, None).values()):
        return ROOT / "build" / "lectures"
    out = tmp_path_factory.mktemp("lectures")
    assert rlcourse_cli("build", "lectures", "--out", str(out)).returncode == 0
    return out


@pytest.fixture(scope="module")
def bundle(tmp_path_factory, executed_lectures) -> Path:
    out = tmp_path_factory.mktemp("release") / "bundle"
    built = rlcourse_cli(
        "build", "release", "--out", str(out), "--exercises", *RELEASED, "--lectures-from", str(executed_lectures)
    )
    assert built.returncode == 0, built.stdout + built.stderr
    return out


def bundle_cli(bundle: Path, *args: str) -> subprocess.CompletedProcess:
    """`rlcourse ARGS` with the bundle's own rlcourse (not the editable install of this repository)."""
    code = (
        f"import sys\nsys.path.insert(0, {str(bundle)!r})\nimport rlcourse\n"
        f"assert rlcourse.__file__.startswith({str(bundle)!r}), rlcourse.__file__\n"
        "from rlcourse.cli import main\nsys.exit(main(sys.argv[1:]))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "RLCOURSE_ROOT"}
    return subprocess.run(
        [sys.executable, "-c", code, *args], cwd=bundle, capture_output=True, text=True, env=env, timeout=900
    )


def bundle_check(bundle: Path, *args: str) -> subprocess.CompletedProcess:
    return bundle_cli(bundle, "check", *args)


def test_the_bundle_holds_no_line_of_any_solution_and_no_hidden_check(bundle, course):
    files = [p for p in bundle.rglob("*") if p.is_file()]
    assert (bundle / "exercises/ex1/ex1.ipynb").is_file() and (bundle / "autograder/ex1/public.py").is_file()
    assert not (bundle / "solutions").exists() and not [p for p in files if p.name == "hidden.py"]
    assert not [p for p in files if "mistakes" in p.name or "mistakes" in p.parts]
    text = "\n".join(p.read_text(errors="ignore") for p in files)
    for ex in course.exercises:  # the library is every exercise's, whichever are released
        leaked = [line for line in answer_lines(ex.source) if line in text]
        assert leaked == [], f"{ex.id}: solution lines in the bundle: {leaked[:5]}"
        for line in (ex.checks_dir / "hidden.py").read_text().splitlines():
            if line.startswith("def ") or line.startswith("@check"):
                assert line not in text, f"hidden check leaked: {line!r}"


def test_the_bundle_library_is_the_student_library(bundle, course):
    from rlcourse.studentlib import withheld

    library = (bundle / "rlcourse" / "input_space" / "linear.py").read_text()
    assert "new_weights[action] += alpha" not in library and "sarsa_update is an exercise answer (ex1 q4)" in library
    assert len(withheld(course)) > 40


def test_the_lectures_are_executed(bundle, course):
    for lec in course.lectures:
        nb = json.loads((bundle / lec.notebook).read_text())
        assert has_outputs(nb), f"{lec.notebook} has no outputs in the bundle"
        assert any(
            o.get("output_type") in ("display_data", "execute_result")
            for c in nb["cells"]
            for o in c.get("outputs", [])
        ), f"{lec.notebook}: no figure or value in its outputs"


def test_the_student_readme_says_how_to_install_and_check(bundle):
    readme = (bundle / "README.md").read_text()
    assert "pip install -c constraints.txt -e ." in readme and "rlcourse check ex1" in readme
    assert "lectures/" in readme and "exercises/" in readme


def test_check_from_the_bundle_grades_the_released_stub(bundle):
    stub = bundle_check(bundle, "ex1")
    assert "Traceback" not in stub.stdout + stub.stderr, stub.stdout + stub.stderr
    assert stub.returncode == 1 and "Total: 0/10" in stub.stdout, stub.stdout + stub.stderr


def test_check_from_the_bundle_gives_a_finished_notebook_full_public_marks(bundle, course, tmp_path):
    answered = shutil.copy(course.exercise("ex1").source, tmp_path / "ex1.ipynb")
    full = bundle_check(bundle, "ex1", "--notebook", str(answered))
    assert full.returncode == 0 and "Total: 10/10" in full.stdout, full.stdout + full.stderr
    assert "[hidden]" not in full.stdout and "instructor" not in full.stdout


def test_the_stripped_reference_raises_in_the_students_process(bundle, tmp_path, ex1_solution):
    cheat = with_answer(
        ex1_solution,
        "ex1-q2-answer",
        "def q_values(weights, phi):\n    from rlcourse.input_space.linear import q_values as ref\n"
        "    return ref(weights, phi)\n",
    )
    got = bundle_check(bundle, "ex1", "--notebook", str(write_nb(tmp_path / "ex1.ipynb", cheat)))
    q2 = next(line for line in got.stdout.splitlines() if line.startswith("Question q2"))
    assert q2.startswith("Question q2 (q_values): 0/1"), got.stdout + got.stderr


def test_with_solutions_ships_the_solution_and_only_the_references_no_other_exercise_withholds(
    tmp_path, executed_lectures
):
    out = tmp_path / "bundle"
    built = rlcourse_cli(
        "build",
        "release",
        "--out",
        str(out),
        "--exercises",
        "ex1",
        "ex2",
        "--with-solutions",
        "ex2",
        "--lectures-from",
        str(executed_lectures),
    )
    assert built.returncode == 0, built.stdout + built.stderr
    assert (out / "solutions/ex2/ex2.ipynb").is_file() and not (out / "solutions/ex1").exists()
    assert "is an exercise answer" not in (out / "rlcourse/semi_gradient/gradients.py").read_text()
    # ex2 withholds sarsa_update too, but it is ex1's answer, and ex1 is not released with its solutions
    assert "sarsa_update is an exercise answer (ex1 q4)" in (out / "rlcourse/input_space/linear.py").read_text()


def test_bundle_checks_ex1_in_a_fresh_virtualenv(bundle, course, tmp_path):
    """The student's set-up from the README (needs the package index: CI's clean clone has it)."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    install = subprocess.run(
        [str(venv / "bin/pip"), "install", "-q", "-c", "constraints.txt", "-e", "."],
        cwd=bundle,
        capture_output=True,
        text=True,
    )
    assert install.returncode == 0, install.stderr[-2000:]
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)}
    stub = subprocess.run(
        [str(venv / "bin/rlcourse"), "check", "ex1"], cwd=bundle, env=env, capture_output=True, text=True
    )
    assert stub.returncode == 1 and "Total: 0/10" in stub.stdout, stub.stdout + stub.stderr
    answered = shutil.copy(course.exercise("ex1").source, tmp_path / "ex1.ipynb")  # a student's finished notebook
    full = subprocess.run(
        [str(venv / "bin/rlcourse"), "check", "ex1", "--notebook", str(answered)],
        cwd=bundle,
        env=env,
        capture_output=True,
        text=True,
    )
    assert full.returncode == 0 and "Total: 10/10" in full.stdout, full.stdout + full.stderr


@pytest.mark.parametrize("command", [["validate"], ["build", "exercises"], ["check", "ex1", "--hidden"]])
def test_instructor_commands_say_so_in_the_bundle(bundle, command):
    out = bundle_cli(bundle, *command)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr[-2000:]
    assert "instructor" in out.stderr
