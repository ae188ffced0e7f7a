"""The process that runs a student's code while it is graded (``python -m rlcourse.grading.worker FD``).

It reads requests (JSON lines) on stdin and answers on file descriptor FD. The checker never trusts it:
answers are plain data (see :mod:`rlcourse.grading.wire`) compared in the checker's own process.
Before the student's code runs, the worker
  * limits its own memory, CPU time and file sizes (resource limits set by :mod:`sandbox` too),
  * replaces the code of the course's reference implementations the exercise asks for, so that a
    question cannot be answered by calling them (every alias and default argument sees the change),
  * installs an audit hook (which cannot be removed) refusing network access, new processes, signals to
    other processes, ctypes, reading the instructor's files and writing outside a scratch directory.
"""
from __future__ import annotations

import builtins
import copy
import io
import linecache
import os
import sys
import traceback
from typing import Any

import numpy as np

from rlcourse.grading import wire

CELL_PREFIX = "<cell "
STDOUT_KEEP = 2000


class _TruncatingWriter(io.TextIOBase):
    """Keeps the first characters printed, counts the rest: printing a million lines costs nothing."""

    def __init__(self) -> None:
        self.kept: list[str] = []
        self.size = 0
        self.dropped = 0

    def writable(self) -> bool:
        return True

    def write(self, s: str) -> int:
        s = str(s)
        room = STDOUT_KEEP - self.size
        if room > 0:
            self.kept.append(s[:room])
            self.size += min(room, len(s))
        self.dropped += max(0, len(s) - max(room, 0))
        return len(s)

    def take(self) -> str:
        text = "".join(self.kept)
        if self.dropped:
            text += f"\n[... {self.dropped} more characters of output not shown]"
        self.kept, self.size, self.dropped = [], 0, 0
        return text


# ---------------------------------------------------------------- the sandbox

_BLOCKED_EVENTS = {
    "os.system": "running shell commands",
    "os.exec": "starting programs",
    "os.posix_spawn": "starting programs",
    "os.spawn": "starting programs",
    "os.fork": "starting processes",
    "os.forkpty": "starting processes",
    "subprocess.Popen": "starting processes",
    "os.kill": "sending signals to processes",
    "os.killpg": "sending signals to processes",
    "signal.pthread_kill": "sending signals",
    "socket.__new__": "network access",
    "socket.connect": "network access",
    "socket.bind": "network access",
    "socket.getaddrinfo": "network access",
    "socket.sendto": "network access",
    "resource.setrlimit": "changing resource limits",
    "resource.prlimit": "changing resource limits",
    "gc.get_objects": "inspecting the grader's objects",
    "gc.get_referrers": "inspecting the grader's objects",
    "gc.get_referents": "inspecting the grader's objects",
    "sys.remote_exec": "attaching to processes",
    "_thread.start_new_thread": "starting threads",
}
_PATH_EVENTS = {  # event -> positions of path arguments that are written to
    "os.remove": (0,), "os.rmdir": (0,), "os.rename": (0, 1), "os.mkdir": (0,), "os.chmod": (0,),
    "os.chown": (0,), "os.truncate": (0,), "os.symlink": (1,), "os.link": (1,), "shutil.rmtree": (0,),
    "os.utime": (0,),
}


def make_audit_hook(scratch: str, protected: list[str]):
    """An audit hook that refuses what grading forbids. It has no off switch and keeps everything it uses
    (paths, tables, helper functions) in its immutable default arguments: the student's code can reach the
    hook but cannot change what it checks, and Python never removes an audit hook once added."""

    def _under(path, roots, _sep=os.sep):
        for root in roots:
            if path == root or path.startswith(root.rstrip(_sep) + _sep):
                return True
        return False

    def hook(event, args, _scratch=os.path.realpath(scratch), _protected=tuple(os.path.realpath(p) for p in protected),
             _blocked=tuple(_BLOCKED_EVENTS.items()), _paths=tuple(_PATH_EVENTS.items()),
             _realpath=os.path.realpath, _fsdecode=os.fsdecode, _under=_under, _isinstance=isinstance,
             _devnull=os.devnull, _write_flags=os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC,
             _refuse=PermissionError, _frozen=("__code__", "__defaults__", "__kwdefaults__"), _len=len,
             _own=make_audit_hook.__code__.co_filename, _getattr=getattr):
        def real(path):
            if _isinstance(path, int):
                return None  # an open descriptor: it was checked when it was opened
            try:
                return _realpath(_fsdecode(path))
            except (TypeError, ValueError):
                return None

        def writable(path, what):
            resolved = real(path)
            if resolved is not None and resolved != _devnull and not _under(resolved, (_scratch,)):
                raise _refuse(f"{what} {_fsdecode(path)!r} is not allowed while grading "
                              "(write files only in the current directory)")

        if event == "open":
            path, mode, flags = args
            resolved = real(path)
            if resolved is not None and _under(resolved, _protected):
                raise _refuse(f"reading {_fsdecode(path)!r} is not allowed while grading")
            if (mode is not None and ("w" in mode or "a" in mode or "x" in mode or "+" in mode)) or (
                    mode is None and flags & _write_flags):
                writable(path, "writing")
            return
        if event == "object.__setattr__" and _len(args) > 1 and args[1] in _frozen:
            # the grader's own functions (this hook among them) and the withheld references stay as they are
            origin = _getattr(_getattr(args[0], "__code__", None), "co_filename", "")
            if origin == _own or origin.startswith("<withheld"):
                raise _refuse(f"changing the grader's function {args[0]!r} is not allowed while grading")
        for name, what in _blocked:
            if event == name:
                raise _refuse(f"{what} is not allowed while grading ({event})")
        if event.startswith("ctypes."):
            raise _refuse(f"ctypes is not allowed while grading ({event})")
        for name, positions in _paths:
            if event == name:
                for i in positions:
                    writable(args[i], "changing")

    return hook


def _isolate_network() -> None:
    """Drop into an empty network namespace where the OS allows it (root, or user namespaces)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.unshare(0x40000000)  # CLONE_NEWNET; failure is fine, the audit hook still refuses sockets
    except (OSError, AttributeError):
        pass


def _limit_resources(memory_mb: int, cpu_seconds: int) -> None:
    import resource
    import signal

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # an over-large file write fails instead of killing us
    limits = {resource.RLIMIT_AS: memory_mb * 2**20, resource.RLIMIT_CPU: cpu_seconds,
              resource.RLIMIT_FSIZE: 64 * 2**20, resource.RLIMIT_CORE: 0}
    for which, value in limits.items():
        try:
            resource.setrlimit(which, (value, value))
        except (ValueError, OSError):
            pass


def _poison(module: str, name: str) -> None:
    """Replace the code of a reference implementation so that every alias of it refuses to run."""
    obj = getattr(sys.modules[module], name)
    message = (f"the course's reference {name} is not available while your work is graded: "
               "implement it yourself")
    namespace: dict[str, Any] = {}
    exec(compile(f"def refuse(*args, **kwargs):\n    raise PermissionError({message!r})", f"<withheld {name}>",
                 "exec"), namespace)
    refuse = namespace["refuse"]
    targets = [obj] if not isinstance(obj, type) else [v for v in vars(obj).values() if callable(v)]
    for fn in targets:
        fn = getattr(fn, "__func__", fn)
        if hasattr(fn, "py_func"):
            # a numba dispatcher: its compiled versions go, and compiling anew (its only way to find a
            # version for the arguments) refuses; the Python original is poisoned below
            fn._clear()
            fn._compile_for_args = refuse
            fn = fn.py_func
        if not hasattr(fn, "__code__"):
            continue
        fn.__code__ = refuse.__code__.replace(co_name=fn.__code__.co_name)
        fn.__defaults__, fn.__kwdefaults__ = None, None


# ---------------------------------------------------------------- student code

def strip_magics(source: str) -> str:
    """IPython magics and shell escapes are not Python: comment them out."""
    if source.lstrip().startswith("%%"):
        return ""
    return "\n".join("# " + line if line.lstrip()[:1] in ("%", "!") else line for line in source.splitlines())


def student_traceback(exc: BaseException) -> str:
    """The traceback trimmed to the student's own cells, ending with the exception itself."""
    frames = traceback.extract_tb(exc.__traceback__)
    own = [f for f in frames if f.filename.startswith(CELL_PREFIX)]
    if frames and frames[-1] not in own and own:
        own.append(frames[-1])  # where it finally broke, e.g. inside numpy
    text = "".join(traceback.format_list(own)) if own else ""
    return text + "".join(traceback.format_exception_only(type(exc), exc)).strip()


def exception_line(exc: BaseException) -> str:
    return "".join(traceback.format_exception_only(type(exc), exc)).strip()


def _run_cell(name: str, source: str, namespace: dict) -> None:
    filename = f"{CELL_PREFIX}{name}>"
    source = strip_magics(source)
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    exec(compile(source, filename, "exec"), namespace)


class Worker:
    def __init__(self, out_fd: int) -> None:
        self.out = os.fdopen(out_fd, "wb", buffering=0)
        self.namespace: dict[str, Any] = {"__name__": "__main__", "__builtins__": builtins}
        self.stdout = _TruncatingWriter()

    def reply(self, message: dict) -> None:
        message["stdout"] = self.stdout.take()
        try:
            data = wire.dumps(message)
        except (TypeError, ValueError) as exc:
            data = wire.dumps({"ok": False, "kind": "wire", "message": f"could not send the answer: {exc}"})
        if len(data) > 64 * 2**20:
            data = wire.dumps({"ok": False, "kind": "wire",
                               "message": f"returned a value of {len(data) / 2**20:.0f} MB, too large to check"})
        self.out.write(data)

    # -- requests

    def load(self, request: dict) -> dict:
        for module in request.get("preload", []):
            __import__(module)
        for cell in request["trusted_cells"]:
            _run_cell(cell["name"], cell["source"], self.namespace)
        for target in request.get("withhold", []):
            module, name = target.split(":")
            __import__(module)
            _poison(module, name)
        _isolate_network()
        sys.addaudithook(make_audit_hook(request["scratch"], request.get("protected", [])))
        cell_errors = {}
        for cell in request["cells"]:
            try:
                _run_cell(cell["name"], cell["source"], self.namespace)
            except BaseException as exc:  # a broken cell costs the functions it defines, not the others
                cell_errors[cell["name"]] = student_traceback(exc)
        return {"ok": True, "cell_errors": cell_errors}

    def _token(self, data: dict) -> Any:
        if "__rng__" in data:
            return np.random.default_rng(data["__rng__"])
        return self._student_function(data["__student__"])

    def _student_function(self, name: str) -> Any:
        if name not in self.namespace:
            raise _Undefined(f"{name} is not defined")
        fn = self.namespace[name]
        if not callable(fn):
            raise _Undefined(f"{name} is defined but is not a function (it is a {type(fn).__name__})")
        return fn

    def call(self, request: dict) -> dict:
        target = request["target"]
        if "__student__" in target:
            fn = self._student_function(target["__student__"])
        else:
            module, name = target["__library__"].split(":")
            if not module.startswith("rlcourse.") or module not in sys.modules:
                raise _Undefined(f"library function {module}:{name} was not preloaded")
            fn = getattr(sys.modules[module], name)
        args = wire.from_plain(request.get("args", []), self._token)
        kwargs = wire.from_plain(request.get("kwargs", {"__dict__": {}}), self._token)
        before = [copy.deepcopy(a) if isinstance(a, np.ndarray) else None for a in args]
        value = fn(*args, **kwargs)
        mutated = [i for i, (a, b) in enumerate(zip(args, before))
                   if b is not None and not (a.shape == b.shape and np.array_equal(a, b, equal_nan=True))]
        return {"ok": True, "value": wire.to_plain(value), "mutated": mutated}

    def serve(self) -> None:
        for line in sys.stdin.buffer:
            request = wire.loads(line)
            try:
                answer = self.load(request) if request["op"] == "load" else self.call(request)
            except _Undefined as exc:
                answer = {"ok": False, "kind": "undefined", "message": str(exc)}
            except wire.WireError as exc:
                answer = {"ok": False, "kind": "wire", "message": f"returned {exc}"}
            except NotImplementedError as exc:
                answer = {"ok": False, "kind": "not_implemented", "message": "not implemented yet",
                          "traceback": student_traceback(exc)}
            except MemoryError as exc:
                answer = {"ok": False, "kind": "memory", "message": exception_line(exc) or "MemoryError",
                          "traceback": student_traceback(exc)}
            except SystemExit as exc:
                answer = {"ok": False, "kind": "exit",
                          "message": f"your code called sys.exit({exc.code!r}); return a value instead"}
            except BaseException as exc:
                answer = {"ok": False, "kind": "error", "message": exception_line(exc),
                          "traceback": student_traceback(exc)}
            self.reply(answer)


class _Undefined(Exception):
    pass


def main(out_fd: int, memory_mb: int, cpu_seconds: int) -> None:
    """Limit this process, then answer requests on stdin until it closes."""
    _limit_resources(memory_mb, cpu_seconds)
    worker = Worker(out_fd)
    sys.stdout = sys.stderr = worker.stdout  # fds 1 and 2 are /dev/null (see sandbox)
    worker.serve()


if __name__ == "__main__":
    main(*(int(x) for x in sys.argv[1:4]))
