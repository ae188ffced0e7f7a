"""The student library (rlcourse.studentlib): every reference and twin is a stub, nothing else changes, it
imports for every exercise, and neither a reference's code nor a solution's answer lines are in it."""

from __future__ import annotations

import ast
import importlib
import inspect
import json
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import ROOT

from rlcourse.studentlib import Withheld, content_hash, strip_source, student_library, withheld

TRIVIAL = 24  # code lines up to this length ("return x", "q = q.copy()") may occur anywhere, and so may
COERCION = re.compile(r"^(\w+) = np\.(asarray|array|atleast_\dd)\(\1\b")  # "x = np.asarray(x, dtype=float)"


BOILERPLATE = {"self.rng = np.random.default_rng(seed)"}  # a seeded generator: set-up, not an answer


def significant(line: str) -> bool:
    return (
        len(line) > TRIVIAL
        and not COERCION.match(line)
        and line not in BOILERPLATE
        and not line.split("\n")[-1].startswith("raise ")
    )  # an argument check (`if bad: raise`): no answer


def plain_call(line: str) -> bool:
    """``u = helper(a, b)``, ``player, dice = opening_roll(rng)``, ``rng.integers(1, 7, size=(512, 2))``: one call
    on names and constants says nothing by itself (the answer is in what is called)."""
    try:
        (stmt,) = ast.parse(line).body
    except (SyntaxError, ValueError):
        return False
    call = stmt.value if isinstance(stmt, (ast.Assign, ast.Return, ast.Expr)) else None
    if not isinstance(call, ast.Call) or not isinstance(call.func, (ast.Name, ast.Attribute)):
        return False
    leaves = [*call.args, *(k.value for k in call.keywords)]
    return all(isinstance(n, (ast.Name, ast.Constant, ast.Tuple, ast.Load)) for leaf in leaves for n in ast.walk(leaf))


@pytest.fixture(scope="module")
def library(course) -> Path:
    return student_library(course)


def run_in(library: Path, code: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter that imports rlcourse from ``library`` (not the editable install)."""
    prologue = (
        f"import sys\nsys.path.insert(0, {str(library)!r})\nimport rlcourse\n"
        f"assert rlcourse.__file__.startswith({str(library)!r}), rlcourse.__file__\n"
    )
    return subprocess.run(
        [sys.executable, "-c", prologue + textwrap.dedent(code)], cwd="/", capture_output=True, text=True, timeout=300
    )


def test_it_is_built_once_per_content_and_reused(course, library):
    assert library.parent == ROOT / "build" / "student-lib" and library.name == content_hash(withheld(course))
    marker = library / "rlcourse" / "__init__.py"
    built = marker.stat().st_mtime_ns
    assert student_library(course) == library and marker.stat().st_mtime_ns == built
    source_caches = [p for p in (ROOT / "rlcourse").rglob("__pycache__")]
    assert source_caches and not [p for p in library.rglob("*.pyc") if p.stat().st_mtime_ns <= built]


def course_copy(course, tmp_path):
    """The course with its root (and so its build/ folder) in ``tmp_path``: the manifest is all a build reads."""
    import dataclasses

    root = tmp_path / "course"
    root.mkdir()
    shutil.copyfile(ROOT / "course.toml", root / "course.toml")
    return dataclasses.replace(course, root=root)


def test_a_build_nobody_used_for_a_day_is_pruned_and_the_others_stay(course, tmp_path):
    import os

    from rlcourse.studentlib import UNUSED_SECONDS

    copy = course_copy(course, tmp_path)
    home = copy.root / "build" / "student-lib"
    stale, recent = home / "0123456789abcdef", home / "fedcba9876543210"
    for folder in (stale, recent):
        (folder / "rlcourse").mkdir(parents=True)
    past = stale.stat().st_mtime - UNUSED_SECONDS - 60
    os.utime(stale, (past, past))
    built = student_library(copy)
    assert built.parent == home and (built / "rlcourse" / "__init__.py").is_file()
    assert not stale.exists() and recent.exists()


def test_builds_racing_for_the_same_content_give_one_whole_library(course, tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    copy = course_copy(course, tmp_path)
    with ThreadPoolExecutor(4) as pool:
        built = set(pool.map(lambda _: student_library(copy), range(4)))
    assert len(built) == 1 and [p.name for p in (copy.root / "build" / "student-lib").iterdir()] == [built.pop().name]


@pytest.mark.parametrize("exercise", ["ex1", "ex2", "ex3", "ex4", "ex5", "ex6", "ex7", "ex8"])
def test_every_exercise_imports_its_preloads_and_setup_cells(course, library, exercise):
    from rlcourse.grading.notebook import imported_modules, read_notebook, setup_cells

    ex = course.exercise(exercise)
    setup = setup_cells(read_notebook(ex.release), ex.id)
    modules = list(dict.fromkeys([*ex.preload, *imported_modules(setup)]))
    code = "".join(f"import {m}\n" for m in modules) + "".join(c["source"] + "\n" for c in setup)
    proc = run_in(library, code)
    assert proc.returncode == 0, f"{ex.id}: {proc.stderr[-3000:]}"


def _defined(library: Path, item: Withheld):
    path = library / Path(*item.module.split(".")).with_suffix(".py")
    if not path.is_file():
        path = path.with_suffix("") / "__init__.py"
    nodes = dict(_walk(ast.parse(path.read_text()).body))
    return nodes[item.qualname]


def _walk(body, prefix=""):
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            yield prefix + node.name, node
            if isinstance(node, ast.ClassDef):
                yield from _walk(node.body, f"{prefix}{node.name}.")


def test_every_withheld_object_is_a_stub_that_says_what_it_is(course, library):
    for item in withheld(course):
        node = _defined(library, item)
        functions = (
            [n for n in node.body if isinstance(n, ast.FunctionDef)] if isinstance(node, ast.ClassDef) else [node]
        )
        assert functions, item.target
        for fn in functions:
            assert len(fn.body) == 1 and isinstance(fn.body[0], ast.Raise), f"{item.target}: {ast.unparse(fn)}"
            assert ast.unparse(fn.body[0]) == f"raise NotImplementedError({item.message!r})"
        assert item.message.startswith(f"{item.qualname} is an exercise answer ({item.exercise}")


def test_signatures_are_kept(course, library):
    for item in withheld(course):
        original = importlib.import_module(item.module)
        for part in item.qualname.split("."):
            original = getattr(original, part)
        original = getattr(original, "py_func", original)
        if inspect.isclass(original):
            continue
        stub = _defined(library, item)
        assert [a.arg for a in stub.args.args] == list(inspect.signature(original).parameters)[: len(stub.args.args)]


def _body_lines(node) -> list[str]:
    """The statements of a function's body, each one text (a loop with its body; lines stripped); of a class,
    its methods' bodies and its other statements (its methods' signatures stay in the student library, and so
    does what a field declaration with a constant default, ``trace: TraceKind = "replacing"``, says: it is the
    signature of a dataclass's ``__init__``)."""
    body = node.body[1:] if ast.get_docstring(node) is not None else node.body
    lines = []
    for stmt in body:
        if isinstance(node, ast.ClassDef) and isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines += _body_lines(stmt)
        elif (
            isinstance(node, ast.ClassDef)
            and isinstance(stmt, ast.AnnAssign)
            and (stmt.value is None or isinstance(stmt.value, ast.Constant))
        ):
            continue
        else:  # a statement, a loop or an if with all it holds, as one text
            lines.append("\n".join(line.strip() for line in ast.unparse(stmt).splitlines()))
    return [line for line in lines if significant(line)]


def _library_text(library: Path) -> str:
    return "\n".join(
        line.strip()
        for p in sorted((library / "rlcourse").rglob("*.py"))
        for line in ast.unparse(ast.parse(p.read_text())).splitlines()
    )


def test_no_withheld_body_is_in_the_library(course, library):
    text = _library_text(library)
    for item in withheld(course):
        original = importlib.import_module(item.module)
        for part in item.qualname.split("."):
            original = getattr(original, part)
        tree = ast.parse(textwrap.dedent(inspect.getsource(getattr(original, "py_func", original))))
        leaked = [line for line in _body_lines(tree.body[0]) if line in text and not plain_call(line)]
        assert leaked == [], f"{item.target}: its code is still in the student library: {leaked[:3]}"


def answer_lines(notebook: Path) -> list[str]:
    """The non-trivial code lines of a solution notebook's answer regions, normalised by ast where possible."""
    lines = []
    for cell in json.loads(notebook.read_text())["cells"]:
        src = "".join(cell["source"])
        if cell["cell_type"] == "code" and "### BEGIN SOLUTION" in src:
            body = src.split("### BEGIN SOLUTION", 1)[1].split("### END SOLUTION", 1)[0]
            lines += [line.split("#")[0].strip() for line in body.splitlines()]
    return [line for line in lines if significant(line)]


def test_no_solution_answer_line_is_in_the_library(course, library):
    text = "\n".join(p.read_text() for p in sorted((library / "rlcourse").rglob("*.py")))
    for ex in course.exercises:
        leaked = [line for line in answer_lines(ex.source) if line in text]
        assert leaked == [], f"{ex.id}: answer lines in the student library: {leaked[:5]}"


# The twins a student could answer with, and the answer each gives in the full library: each must compute the
# reference there (so it is a real twin) and raise NotImplementedError in the student library.
TWINS = {
    "scaled distances (ex1 q1)": """
        from rlcourse.input_space.features import _scaled_sq_distances
        got = np.exp(-0.5 * _scaled_sq_distances(S, C, W))
        want = np.exp(-0.5 * (((S[:, None, :] - C) / W) ** 2).sum(-1))""",
    "normalised RBF with a centre at the state (ex1 q1)": """
        from rlcourse.input_space.features import normalized_rbf_features
        got = np.stack([(lambda p: p[:-1] / p[-1])(normalized_rbf_features(s, np.vstack([C, s]), W)) for s in S])
        want = np.exp(-0.5 * (((S[:, None, :] - C) / W) ** 2).sum(-1))""",
    "the separable plan at any centres (ex1 q1)": """
        from rlcourse.input_space.features import _SeparablePlan
        axes = [np.unique(C[:, d]) for d in range(2)]      # any centres lie on the grid of their coordinates
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
        index = [np.searchsorted(axes[0], c[0]) * len(axes[1]) + np.searchsorted(axes[1], c[1]) for c in C]
        got = _SeparablePlan.from_grids([(grid, W)])(S)[:, index]
        want = np.exp(-0.5 * (((S[:, None, :] - C) / W) ** 2).sum(-1))""",
    "SarsaLambda's q_values (ex1 q2)": """
        from rlcourse.input_space.linear import SarsaLambda
        agent = SarsaLambda(1, 3, 4, alpha=0.1)
        agent.weights[0] = Wq
        got = agent.q_values(phi[None])[0]
        want = Wq @ phi""",
    "SarsaLambda with λ = 0 (ex1 q4)": """
        from rlcourse.input_space.linear import SarsaLambda
        agent = SarsaLambda(1, 3, 4, alpha=0.1, gamma=0.9, lam=0.0, trace="accumulating")
        agent.weights[0] = Wq
        agent.update(phi[None], np.array([1]), np.array([-1.0]), phi2[None], np.array([2]), np.array([False]))
        got = agent.weights[0]
        want = Wq.copy()
        want[1] += 0.1 * (-1.0 + 0.9 * Wq[2] @ phi2 - Wq[1] @ phi) * phi""",
    "the 16-state task's Q-learning step with only a' available (ex1 q4, ex2 q1)": """
        from rlcourse.inductive_bias.sixteen_states import q_learning_update
        w = Wq.copy()
        delta = q_learning_update(w, phi, 1, -1.0, phi2, np.eye(3)[2], False, 0.1, 0.9)
        got = [*w.ravel(), delta]
        want_delta = -1.0 + 0.9 * Wq[2] @ phi2 - Wq[1] @ phi
        want = Wq.copy()
        want[1] += 0.1 * want_delta * phi
        want = [*want.ravel(), want_delta]""",
    "batch ε-greedy (ex1 q3)": """
        from rlcourse.policies import batch_epsilon_greedy
        got = batch_epsilon_greedy(np.array([[0.1, 0.7, 0.3]]), 0.0, np.random.default_rng(0))[0]
        want = 1""",
    "the greedy choice inside ε-greedy (ex1 q3)": """
        from rlcourse.policies import greedy
        def eps(q, epsilon, rng):
            return int(rng.integers(len(q))) if rng.random() < epsilon else greedy(q, rng)
        got = [eps(np.array([1.0, 3.0, 3.0]), 0.2, np.random.default_rng(s)) for s in range(50)]
        want = [ref_eps(np.array([1.0, 3.0, 3.0]), 0.2, np.random.default_rng(s)) for s in range(50)]""",
    "the view cells' aligned distances (ex6 q3)": """
        from rlcourse.navigation.view_cells import ViewCells
        rng = np.random.default_rng(0)
        view, stored = rng.random((12, 3)), rng.random((12, 3))
        cells = ViewCells(align=True)
        cells.recruit(stored)
        shift = int(cells.distances(view)[1][0])
        got = [shift, float(np.linalg.norm(np.roll(view, shift, axis=0) - stored))]
        squared = [((np.roll(view, s, axis=0) - stored) ** 2).sum() for s in range(12)]
        want = [int(np.argmin(squared)), float(np.sqrt(min(squared)))]""",
    "the expectation over a one-transition chain (ex2 q1-q3, ex1 q4)": """
        from rlcourse.semi_gradient.gradients import LinearMRP, expected_gradient
        x = np.zeros((2, 12))
        x[0, 4:8], x[1, 8:12] = phi, phi2                     # features e_a ⊗ φ(s) and e_a' ⊗ φ(s'), a = 1, a' = 2
        chain = LinearMRP(x, np.array([[0.0, 1.0], [0.0, 1.0]]), np.array([[0.0, -1.0], [0.0, 0.0]]),
                          np.array([1.0, 0.0]), 0.9)
        got = [chain.td_errors(Wq.ravel())[0, 1], *expected_gradient(chain, Wq.ravel(), "semi")]
        delta = -1.0 + 0.9 * Wq[2] @ phi2 - Wq[1] @ phi
        want = np.zeros((3, 4))
        want[1] = -delta * phi
        want = [delta, *want.ravel()]""",
    "the Gabor bank's patch indices (ex6 q2)": """
        from rlcourse.navigation.gabor import patch_indices
        rng = np.random.default_rng(0)
        image, kernels, locations = rng.random((12, 20)), rng.random((2, 3, 3)) + 1j * rng.random((2, 3, 3)), \
            np.array([[0, 0], [5, 19], [11, 7]])
        rows, cols = patch_indices(image.shape, locations, 3)
        got = np.abs(image[rows, cols].reshape(3, -1) @ kernels.reshape(2, -1).T)
        want = [[abs(sum(image[min(max(r + v, 0), 11), (c + u) % 20] * k[v + 1, u + 1]
                         for v in (-1, 0, 1) for u in (-1, 0, 1))) for k in kernels] for r, c in locations]""",
    "the exact feature expectations of a chain through the demonstrations' states (ex8 q1)": """
        from rlcourse.apprenticeship.irl import policy_feature_expectations
        demos = np.array([[0, 1, 2], [2, 2, 2]])
        m, T = demos.shape
        chain = np.arange(m * T).reshape(m, T)              # a state per (demonstration, step), leading to the next
        next_state = np.minimum(chain + 1, chain[:, -1:]).reshape(-1, 1)
        start = np.zeros(m * T)
        start[chain[:, 0]] = 1 / m
        got = policy_feature_expectations(next_state, np.zeros(m * T, int), np.eye(3)[demos.ravel()], start, 0.5, T)
        want = [0.5, 0.25, 1.0]""",
    "the pixel pipeline's grayscale and crop wrappers (ex7 q1)": """
        from rlcourse.car_racing.wrappers import Crop, Grayscale
        frame = np.random.default_rng(0).integers(0, 256, size=(96, 96, 3)).astype(np.uint8)
        crop = Crop.__new__(Crop)
        crop.rows, crop.cols = slice(0, 84), slice(6, 90)
        got = crop.observation(Grayscale.observation(None, frame))
        want = np.rint(frame @ np.array([0.299, 0.587, 0.114]))[0:84, 6:90]""",
    "the genetic algorithm's next generation, whose first rows are the elites (ex7 q5)": """
        from rlcourse.car_racing.genetic import GAConfig, next_generation
        population, fitness = np.arange(12.0).reshape(6, 2), np.array([3.0, 9.0, 1.0, 7.0, 5.0, 0.0])
        got = next_generation(population, fitness, GAConfig(n_elite=2, n_parents=3), np.random.default_rng(0))[:2]
        want = population[[1, 3]]""",
}

FIXTURE = """
import numpy as np
S = np.array([[-0.45, 0.01], [0.5, -0.05], [0.0, 0.0]])
C = np.array([[-1.2, -0.07], [-0.5, 0.0], [0.1, 0.03], [0.6, 0.07]])
W = np.array([0.3, 0.02])
Wq = np.arange(12.0).reshape(3, 4) / 10
phi, phi2 = np.array([0.2, 0.5, 0.1, 0.9]), np.array([0.7, 0.1, 0.3, 0.4])
def ref_eps(q, eps, rng):  # ex1 q3 as the notebook asks: explore with prob eps, else argmax, ties at random
    if rng.random() < eps:
        return int(rng.integers(len(q)))
    best = np.flatnonzero(q == q.max())
    return int(best[0]) if len(best) == 1 else int(rng.choice(best))
"""


@pytest.mark.parametrize("name", list(TWINS))
def test_a_twin_computes_the_answer_in_the_full_library_and_raises_in_the_student_library(library, name):
    code = (
        FIXTURE
        + textwrap.dedent(TWINS[name])
        + "\nassert np.allclose(np.asarray(got, float), np.asarray(want, float)), (got, want)\nprint('answered')\n"
    )
    full = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert full.returncode == 0 and "answered" in full.stdout, f"not a twin in the full library: {full.stderr}"
    stripped = run_in(library, code)
    assert stripped.returncode != 0, stripped.stdout
    assert "NotImplementedError" in stripped.stderr and "is an exercise answer (ex" in stripped.stderr, stripped.stderr


def test_a_withheld_method_leaves_the_rest_of_its_class():
    source = textwrap.dedent('''
        import numpy as np

        class Agent:
            """An agent."""
            scale = 2.0

            def act(self, q):  # keeps this comment
                return int(np.argmax(q))

            @property
            def update(self):
                """The answer."""
                return self.scale * 3

        def helper(x, *args, y=1, **kw):
            return x + y
        ''')
    items = [Withheld("m", "Agent.update", "ex9", "q1"), Withheld("m", "helper", "ex9", "")]
    out = strip_source(source, items)
    assert "def act(self, q):  # keeps this comment\n        return int(np.argmax(q))" in out
    assert "scale = 2.0" in out and "self.scale * 3" not in out and "x + y" not in out
    namespace: dict = {}
    exec(out, namespace)
    assert namespace["Agent"]().act([0, 2, 1]) == 1
    with pytest.raises(NotImplementedError, match=r"Agent.update is an exercise answer \(ex9 q1\)"):
        namespace["Agent"]().update  # noqa: B018 (the attribute access itself must raise)
    with pytest.raises(NotImplementedError, match=r"helper is an exercise answer \(ex9\): it is not in the"):
        namespace["helper"](1, 2, y=3, z=4)
    assert str(inspect.signature(namespace["helper"])) == "(x, *args, y=1, **kw)"


def test_a_withhold_entry_that_names_nothing_is_a_clear_error():
    with pytest.raises(ValueError, match="withholds nosuch from m.py, which defines no such function"):
        strip_source("def f():\n    return 1\n", [Withheld("m", "nosuch", "ex1", "")], filename="m.py")


def test_re_exports_are_the_stubs(library):
    proc = run_in(
        library,
        """
        import numpy as np
        import rlcourse.backgammon as bg, rlcourse.backgammon.encoding as enc
        import rlcourse.dqn as dqn, rlcourse.dqn.core as core
        assert bg.encode is enc.encode and dqn.ReplayBuffer is core.ReplayBuffer
        for call in (lambda: bg.encode(np.zeros(26, dtype=np.int8), 0), lambda: dqn.ReplayBuffer(10, 4)):
            try:
                call()
            except NotImplementedError as exc:
                print(exc)
        """,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [
        "encode is an exercise answer (ex3 q1): it is not in the student library",
        "ReplayBuffer is an exercise answer (ex4 q1): it is not in the student library",
    ]
