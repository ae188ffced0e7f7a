"""Shared fixtures: the course, notebooks derived from the ex1 solution, a course copy with short limits."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


@pytest.fixture
def one_torch_thread():
    """One torch thread during the test (the suite's rule), the count restored after."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="session")
def course():
    from rlcourse.course import load

    return load(ROOT)


@pytest.fixture(scope="session")
def ex1_solution() -> dict:
    return json.loads((ROOT / "solutions" / "ex1" / "ex1.ipynb").read_text())


def with_answer(nb: dict, grade_id: str, source: str) -> dict:
    """A copy of ``nb`` whose answer cell ``grade_id`` holds ``source``."""
    nb = copy.deepcopy(nb)
    for cell in nb["cells"]:
        if cell.get("metadata", {}).get("nbgrader", {}).get("grade_id") == grade_id:
            cell["source"] = source
            return nb
    raise KeyError(grade_id)


def write_nb(path: Path, nb: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(nb))
    return path


@pytest.fixture
def short_course(tmp_path) -> Path:
    """A course folder sharing this repository's notebooks and checks, with a 4 s limit per question."""
    root = tmp_path / "course"
    root.mkdir()
    for name in ("solutions", "exercises", "autograder", "lectures"):
        (root / name).symlink_to(ROOT / name)
    text = (ROOT / "course.toml").read_text().replace("time_limit = 20 ", "time_limit = 4 ")
    (root / "course.toml").write_text(text)
    return root


def rlcourse_cli(*args: str, cwd: Path = ROOT, env: dict | None = None) -> subprocess.CompletedProcess:
    full_env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", **(env or {})}
    return subprocess.run([str(BIN / "rlcourse"), *args], cwd=cwd, capture_output=True, text=True, env=full_env)


def public_checks(exercise: str):
    """An exercise's public check module, loaded as the engine loads it (its checks kept out of any registry)."""
    import importlib.util

    from rlcourse.grading.checks import collecting

    spec = importlib.util.spec_from_file_location(
        f"{exercise}_public_for_tests", ROOT / "autograder" / exercise / "public.py"
    )
    module = importlib.util.module_from_spec(spec)
    with collecting(f"tests.{exercise}.public", hidden=False):
        spec.loader.exec_module(module)
    return module
