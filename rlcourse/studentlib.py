"""The student library: ``rlcourse/`` without the answers.

Every object listed in an exercise's ``withhold`` (``course.toml``, "module:name" or "module:Class.method") is
replaced, by an AST transformation of its module's source, with a stub of the same signature whose body raises
``NotImplementedError("<name> is an exercise answer (exN qK): it is not in the student library")``; a withheld
class keeps its name and its methods' signatures, every method a stub. The rest of each file is kept verbatim,
so re-exports (``from .x import y``) keep working and the set-up cells and preloads import as before.

:func:`student_library` builds it once per content (``build/student-lib/<hash>/``, atomically) and returns the
folder to put first on ``sys.path``. The student bundle (:mod:`rlcourse.build`) uses :func:`write_library` with
``answering=True``: there a stub answers from the table of calls recorded when the public checks graded the
solution (:func:`use_recorded_answers`), but only in the checker that loaded the table, never in the student's
process.
"""

from __future__ import annotations

import ast
import base64
import copy
import hashlib
import importlib
import json
import os
import shutil
import sys
import tempfile
import threading
import time
import types
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from rlcourse.course import Course
from rlcourse.course import load as load_course
from rlcourse.grading.notebook import parse_python
from rlcourse.grading.wire import WireError, from_plain, to_plain

PACKAGE = Path(__file__).resolve().parent
IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc", ".ipynb_checkpoints")
_COMPILED = {"njit", "jit", "vectorize", "guvectorize", "cfunc"}  # numba decorators
UNUSED_SECONDS = 24 * 3600  # a student library no grading run asked for in a day is removed
CHECK_BUDGET = 2**22  # bytes of answers to a check's nested calls (a learning loop's) before they are dropped


@dataclass(frozen=True)
class Withheld:
    module: str  # "rlcourse.input_space.linear"
    qualname: str  # "sarsa_update", "SarsaLambda" or "SarsaLambda.update"
    exercise: str
    question: str  # "" for a twin whose name is not a question's function

    @property
    def target(self) -> str:
        return f"{self.module}:{self.qualname}"

    @property
    def message(self) -> str:
        where = f"{self.exercise} {self.question}".strip()
        return f"{self.qualname} is an exercise answer ({where}): it is not in the student library"


def withheld(course: Course) -> list[Withheld]:
    """Every withheld object of every exercise, in manifest order (the first exercise naming one owns it)."""
    found: dict[str, Withheld] = {}
    for ex in course.exercises:
        for target in ex.withhold:
            module, sep, qualname = target.partition(":")
            if not sep or not module.startswith("rlcourse") or not qualname:
                raise ValueError(
                    f"course.toml: exercise {ex.id} withholds {target!r}; write it as "
                    "'rlcourse.module:name' or 'rlcourse.module:Class.method'"
                )
            question = next((q.id for q in ex.autograded if set(qualname.split(".")) & set(q.functions)), "")
            found.setdefault(target, Withheld(module, qualname, ex.id, question))
    return list(found.values())


# ---------------------------------------------------------------- the AST transformation


def _stub_body(item: Withheld, answering: bool) -> list[ast.stmt]:
    if answering:
        code = (
            f"return __import__('rlcourse.studentlib', fromlist=['recorded_answer'])"
            f".recorded_answer({item.target!r}, {item.message!r}, locals())"
        )
    else:
        code = f"raise NotImplementedError({item.message!r})"
    return parse_python(code).body


def _is_compiled(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    names = {
        n.id if isinstance(n, ast.Name) else n.attr
        for d in node.decorator_list
        for n in ast.walk(d)
        if isinstance(n, (ast.Name, ast.Attribute))
    }
    return bool(names & _COMPILED)


def _stub_function(node: ast.FunctionDef | ast.AsyncFunctionDef, item: Withheld, answering: bool) -> ast.stmt:
    # in the bundle a compiled kernel's stub is plain Python, so that it can look its answer up
    decorators = [] if answering and _is_compiled(node) else node.decorator_list
    stub = type(node)(
        name=node.name,
        args=node.args,
        decorator_list=decorators,
        returns=node.returns,
        type_comment=None,
        body=_stub_body(item, answering),
        **({"type_params": node.type_params} if hasattr(node, "type_params") else {}),
    )
    return ast.fix_missing_locations(ast.copy_location(stub, node))


def _stub_class(node: ast.ClassDef, item: Withheld) -> ast.ClassDef:
    """The class with only its methods' signatures, each raising; decorators (a dataclass's generated
    ``__init__``) go, and an ``__init__`` that raises takes their place when the class had none."""
    methods = [
        _stub_function(n, item, answering=False)
        for n in node.body
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
    ]
    if not any(m.name == "__init__" for m in methods):
        init = parse_python("def __init__(self, *args, **kwargs): pass").body[0]
        init.body = _stub_body(item, answering=False)
        methods.insert(0, init)
    stub = ast.ClassDef(
        name=node.name,
        bases=node.bases,
        keywords=node.keywords,
        decorator_list=[],
        body=methods,
        **({"type_params": node.type_params} if hasattr(node, "type_params") else {}),
    )
    return ast.fix_missing_locations(ast.copy_location(stub, node))


def _definitions(body: list[ast.stmt], prefix: str = ""):
    """(qualname, node) of the functions and classes defined at module level and inside classes."""
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            yield prefix + node.name, node
            if isinstance(node, ast.ClassDef):
                yield from _definitions(node.body, f"{prefix}{node.name}.")


def strip_source(source: str, items: list[Withheld], answering: bool = False, filename: str = "<module>") -> str:
    """``source`` with each of ``items`` (all of this module) replaced by its stub; other lines verbatim."""
    lines = source.splitlines(keepends=True)
    tree = parse_python(source, filename)
    defined = dict(_definitions(tree.body))
    wanted = {item.qualname: item for item in items}
    missing = sorted(set(wanted) - set(defined))
    if missing:
        raise ValueError(
            f"course.toml withholds {', '.join(missing)} from {filename}, which defines no such "
            "function or class (a def or class statement): fix the withhold list"
        )
    # outermost first, so that a method inside a withheld class is covered by the class's stub
    replacements: list[tuple[int, int, str]] = []
    for qualname in sorted(wanted, key=lambda q: q.count(".")):
        node, item = defined[qualname], wanted[qualname]
        first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
        if any(a <= first and node.end_lineno <= b for a, b, _ in replacements):
            continue
        stub = _stub_class(node, item) if isinstance(node, ast.ClassDef) else _stub_function(node, item, answering)
        indent = " " * node.col_offset
        text = "".join(f"{indent}{line}\n" for line in ast.unparse(stub).splitlines())
        replacements.append((first, node.end_lineno, text))
    for first, last, text in sorted(replacements, reverse=True):
        lines[first - 1 : last] = [text]
    result = "".join(lines)
    compile(result, filename, "exec")  # a stub that does not compile is a bug here, not in the course
    return result


def _module_file(item: Withheld) -> Path:
    relative = Path(*item.module.split(".")[1:])
    path = (
        PACKAGE / relative / "__init__.py" if (PACKAGE / relative).is_dir() else PACKAGE / relative.with_suffix(".py")
    )
    if not path.is_file():
        raise ValueError(
            f"course.toml withholds {item.target}, but there is no module {item.module} "
            f"({path} does not exist): fix the withhold list"
        )
    return path


def write_library(
    dest: Path, items: list[Withheld], answering: bool = False, keep: frozenset[str] = frozenset()
) -> Path:
    """Copy ``rlcourse/`` into ``dest/rlcourse`` (no caches) with ``items``
    stubbed, except those whose target is in ``keep`` (an exercise released with its solutions); returns ``dest``."""
    shutil.copytree(PACKAGE, dest / "rlcourse", ignore=IGNORED)
    by_file: dict[Path, list[Withheld]] = {}
    for item in items:
        if item.target in keep:
            continue
        by_file.setdefault(_module_file(item), []).append(item)
    for path, group in by_file.items():
        stripped = strip_source(path.read_text(), group, answering, str(path.relative_to(PACKAGE.parent)))
        (dest / "rlcourse" / path.relative_to(PACKAGE)).write_text(stripped)
    return dest


def content_hash(items: list[Withheld]) -> str:
    """Covers every file of the library (this builder included) and the withhold lists."""
    digest = hashlib.sha256(json.dumps([(i.target, i.exercise, i.question) for i in items]).encode())
    for path in sorted(p for p in PACKAGE.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        digest.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def student_library(course: Course | None = None) -> Path:
    """The folder D whose ``D/rlcourse`` is the student library (put D first on ``sys.path``).

    Built under ``build/student-lib/<content hash>/`` the first time and reused after, so it is cheap to call
    for every grading run; a build is moved into place in one rename, so a reader never sees half of one."""
    course = course or load_course(check_notebooks=False)
    items = withheld(course)
    home = course.root / "build" / "student-lib"
    final = home / content_hash(items)
    if (final / "rlcourse" / "__init__.py").is_file():
        os.utime(final)  # in use: not pruned
        return final
    home.mkdir(parents=True, exist_ok=True)
    _prune(home)
    tmp = Path(tempfile.mkdtemp(prefix=".building-", dir=home))
    try:
        write_library(tmp, items)
        tmp.chmod(0o755)  # mkdtemp's 0700 would hide it from the jailed student's own uid (lazy imports fail)
        try:
            os.rename(tmp, final)
        except OSError:  # another grading run finished the same build first: use that one
            if not (final / "rlcourse" / "__init__.py").is_file():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final


def _prune(home: Path) -> None:
    """Remove the builds no grading run has used for :data:`UNUSED_SECONDS` (every edit of the library makes a
    new one; a run in progress keeps its own fresh by asking for it)."""
    old = time.time() - UNUSED_SECONDS
    for build in home.iterdir():
        if build.is_dir() and build.stat().st_mtime < old:
            shutil.rmtree(build, ignore_errors=True)


# ---------------------------------------------------------------- recorded answers (the bundle's checker side)


class InstructorOnly(RuntimeError):
    """A public check asked a stripped reference about inputs the bundle has no recorded answer for."""


def _jsonable(plain: Any) -> Any:
    """Wire data (:func:`to_plain`, whose arrays carry raw bytes) as JSON data: bytes become base64."""
    if type(plain) is bytes:
        return {"__b64__": base64.b64encode(plain).decode("ascii")}
    if type(plain) is list:
        return [_jsonable(x) for x in plain]
    if type(plain) is dict:
        return {k: _jsonable(v) for k, v in plain.items()}
    return plain


def _unjsonable(data: Any) -> Any:
    if type(data) is list:
        return [_unjsonable(x) for x in data]
    if type(data) is dict:
        if data.keys() == {"__b64__"}:
            return base64.b64decode(data["__b64__"])
        return {k: _unjsonable(v) for k, v in data.items()}
    return data


def _canonical(obj: Any, depth: int = 0) -> Any:
    """Plain, order-independent data for hashing a call's arguments (arrays, nets, generators, objects)."""
    if depth > 32:
        return "<deep>"
    if type(obj) in (list, tuple):
        return [type(obj).__name__, [_canonical(x, depth + 1) for x in obj]]
    if type(obj) is dict:
        return ["dict", sorted(([repr(k), _canonical(v, depth + 1)] for k, v in obj.items()), key=str)]
    try:
        return _jsonable(to_plain(obj))
    except WireError:
        pass
    if isinstance(obj, np.random.Generator):
        return ["rng", _canonical(obj.bit_generator.state, depth + 1)]
    if hasattr(obj, "state_dict") and callable(obj.state_dict):  # a torch module: its class and weights
        return [type(obj).__qualname__, _canonical(dict(obj.state_dict()), depth + 1)]
    if isinstance(obj, np.ndarray):
        return ["ndarray", str(obj.dtype), obj.tolist()]
    if callable(obj) and hasattr(obj, "__qualname__"):
        return ["callable", getattr(obj, "__module__", ""), obj.__qualname__]
    if hasattr(obj, "__dict__"):
        return [type(obj).__qualname__, _canonical(vars(obj), depth + 1)]
    return [type(obj).__qualname__, repr(obj)]


def call_key(target: str, arguments: dict[str, Any]) -> str:
    """A canonical hash of a call of ``target`` ("module:qualname") with these bound arguments."""
    return hashlib.sha256(json.dumps([target, _canonical(arguments)], sort_keys=True).encode()).hexdigest()


_TABLE: dict[str, dict] = {}
_CHECKER_PID: list[int] = []


def use_recorded_answers(table_file: str | Path) -> None:
    """In the checker only (the bundle's public checks call this when they load): stripped references answer
    the calls recorded in ``table_file``. A forked or other process keeps getting NotImplementedError."""
    _TABLE.update(json.loads(Path(table_file).read_text()))
    _CHECKER_PID[:] = [os.getpid()]


def recorded_answer(target: str, message: str, arguments: dict[str, Any]) -> Any:
    """The body of a stub in the bundle: the recorded return value in the checker, NotImplementedError elsewhere."""
    if _CHECKER_PID != [os.getpid()]:
        raise NotImplementedError(message)
    entry = _TABLE.get(call_key(target, arguments))
    if entry is None:
        raise InstructorOnly(
            f"{target} has no recorded answer for these inputs (the reference is not in the "
            "student bundle): this check can only be decided by the instructor's grader"
        )
    for name, value in entry.get("mutated", {}).items():
        arguments[name][...] = from_plain(_unjsonable(value))
    return from_plain(_unjsonable(entry["value"]))


def _is_plain(obj: Any, depth: int = 0) -> bool:
    """Data a recorded answer can stand in for: numbers, strings, Fractions, numeric arrays, module-level functions,
    and lists, tuples and dicts of them. Not a Generator, a network, a tensor, an object or a closure: what a call
    does to those (drawing numbers, training) would not happen when its answer is replayed."""
    if depth > 32:
        return False
    if obj is None or type(obj) in (bool, int, float, str, Fraction):
        return True
    if isinstance(obj, np.generic) or type(obj) is np.ndarray:
        return obj.dtype.kind in "biufc"
    if type(obj) in (list, tuple):
        return all(_is_plain(x, depth + 1) for x in obj)
    if type(obj) is dict:
        return all(type(k) is str and _is_plain(v, depth + 1) for k, v in obj.items())
    # a function defined at module level (a library learner, say) is its name: the bundle's is the same one
    return isinstance(obj, types.FunctionType) and "<" not in obj.__qualname__


class CallRecorder:
    """While active, records every call of the withheld functions made in this process (the checker) that a
    recorded answer can stand in for: plain arguments and value, no exception, nothing changed in place but
    top-level argument arrays (replayed too). The table the bundle's stubs answer from."""

    def __init__(self, items: list[Withheld], callers: set[str] = frozenset(), budget: int = CHECK_BUDGET):
        """``callers``: the files of the check modules. Their own calls are always recorded; the calls made further
        down (by library code a check calls, e.g. a learning loop) while their answers stay within ``budget``
        bytes for that check: past it, that check's are dropped and left to the instructor's grader."""
        self.callers, self.budget = set(callers), budget
        self._nested: dict[Any, set[str]] = {}  # per check (its code): keys first recorded further down
        self._spent: dict[Any, int] = {}
        self.closed: set[Any] = set()  # checks whose nested calls outgrew the budget
        self.codes: dict[Any, str] = {}
        for item in items:
            if "." in item.qualname:  # a method: its instance is not plain data, so never recorded
                continue
            obj: Any = importlib.import_module(item.module)
            for part in item.qualname.split("."):
                obj = getattr(obj, part)
            code = getattr(getattr(obj, "py_func", obj), "__code__", None)
            if code is not None and not hasattr(obj, "py_func"):  # compiled kernels run no Python frame
                self.codes[code] = item.target
        self.table: dict[str, dict] = {}
        self.unplain = 0  # calls left to the instructor: not plain data, an exception, or an in-place change
        self.failed = 0  # calls that could not be recorded because of an error here
        self.dropped = 0  # recorded nested calls dropped when their check outgrew its budget

    def _trace(self, frame, event: str, arg: Any):
        target = self.codes.get(frame.f_code)
        if target is None or event != "call":
            return None
        direct = frame.f_back is not None and frame.f_back.f_code.co_filename in self.callers
        check = self._check_of(frame)
        if not direct and check in self.closed:
            return None
        arguments = dict(frame.f_locals)
        if not _is_plain(arguments):
            self.unplain += 1
            return None
        try:
            key, before = call_key(target, arguments), copy.deepcopy(arguments)
        except Exception:  # noqa: BLE001 - a call that cannot be recorded stays the instructor's, never breaks a check
            self.failed += 1
            return None
        frame.f_trace_lines = False
        raised = []

        def local(frame, event: str, arg: Any):
            if event == "exception":
                raised.append(arg)
            elif event == "return":
                self._returned(target, key, before, arguments, arg, bool(raised), None if direct else check)
            return local

        return local

    def _check_of(self, frame) -> Any:
        """The code of the outermost frame in a check module: the check this call is made for."""
        check = None
        while frame is not None:
            if frame.f_code.co_filename in self.callers:
                check = frame.f_code
            frame = frame.f_back
        return check

    def _returned(
        self, target: str, key: str, before: dict, arguments: dict, value: Any, raised: bool, nested_in: Any
    ) -> None:
        """``nested_in``: the check a nested call was made for, None for a check's own call."""
        try:
            changed = [k for k in arguments if call_key(target, {k: arguments[k]}) != call_key(target, {k: before[k]})]
            if raised or not _is_plain(value) or any(type(arguments[k]) is not np.ndarray for k in changed):
                self.unplain += 1
                return
            entry = {"value": _jsonable(to_plain(value))}
            if changed:
                entry["mutated"] = {k: _jsonable(to_plain(arguments[k])) for k in changed}
            if nested_in is None:
                for keys in self._nested.values():
                    keys.discard(key)  # a check's own call: kept whatever happens to nested ones
            elif key not in self.table:
                self._nested.setdefault(nested_in, set()).add(key)
                self._spent[nested_in] = self._spent.get(nested_in, 0) + len(json.dumps(entry))
            self.table[key] = entry
            if nested_in is not None and self._spent.get(nested_in, 0) > self.budget and nested_in not in self.closed:
                self.closed.add(nested_in)
                dropped = self._nested.pop(nested_in, set())
                for old in dropped:
                    del self.table[old]
                self.dropped += len(dropped)
        except Exception:  # noqa: BLE001 - as above
            self.failed += 1

    def __enter__(self) -> CallRecorder:
        sys.settrace(self._trace)
        threading.settrace(self._trace)
        return self

    def __exit__(self, *exc) -> None:
        sys.settrace(None)
        threading.settrace(None)
