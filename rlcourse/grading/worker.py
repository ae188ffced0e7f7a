"""The process that runs a student's code while it is graded (``python -m rlcourse.grading.worker FD``).

It reads requests (wire frames) on stdin and answers on file descriptor FD. The checker never trusts it:
answers are plain data (see :mod:`rlcourse.grading.wire`) compared in the checker's own process. Nothing here
defends anything: the worker runs inside the jail (:mod:`rlcourse.grading.jail`), whose world holds no answer
(the library it imports is the student library) and no way to the grader, so the student's code may do
whatever it likes to this process.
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
ANSWER_LIMIT = 64 * 2**20  # the checker refuses larger answers too (it does not rely on this process)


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


# ---------------------------------------------------------------- limits


def _limit_resources(memory_mb: int, cpu_seconds: int) -> None:
    """The limits of an unjailed worker (the jail sets its own, tighter ones, before this runs)."""
    import resource
    import signal

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # an over-large file write fails instead of killing us
    limits = {
        resource.RLIMIT_AS: memory_mb * 2**20,
        resource.RLIMIT_CPU: cpu_seconds,
        resource.RLIMIT_FSIZE: 64 * 2**20,
        resource.RLIMIT_CORE: 0,
    }
    for which, value in limits.items():
        soft, hard = resource.getrlimit(which)
        value = value if hard == resource.RLIM_INFINITY else min(value, hard)
        resource.setrlimit(which, (value, value))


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
        self.objects: dict[int, Any] = {}

    def reply(self, message: dict) -> None:
        message["stdout"] = self.stdout.take()
        try:
            data = wire.dumps(message)
        except (TypeError, ValueError) as exc:
            data = wire.dumps({"ok": False, "kind": "wire", "message": f"could not send the answer: {exc}"})
        if len(data) > ANSWER_LIMIT:
            data = wire.dumps(
                {
                    "ok": False,
                    "kind": "wire",
                    "message": f"returned a value of {len(data) / 2**20:.0f} MB, too large to check",
                }
            )
        self.out.write(data)

    # -- requests

    def load(self, request: dict) -> dict:
        for module in request.get("preload", []):
            __import__(module)
        for cell in request["trusted_cells"]:
            _run_cell(cell["name"], cell["source"], self.namespace)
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
        if "__object__" in data:
            return self._object(data["__object__"])
        if "__callback__" in data:
            return self._callback(data["__callback__"], bool(data.get("pure")))
        return self._student_function(data["__student__"])

    def _student_function(self, name: str) -> Any:
        if name not in self.namespace:
            raise _Undefined(f"{name} is not defined")
        fn = self.namespace[name]
        if not callable(fn):
            raise _Undefined(f"{name} is defined but is not a function (it is a {type(fn).__name__})")
        return fn

    def _callback(self, key: Any, pure: bool) -> Any:
        """A function that runs in the checker: each call sends its arguments there and waits for the value. A
        ``pure`` one (the same arguments always give the same value) asks the checker once per distinct call."""
        answers: dict[bytes, Any] = {}

        def call_checker(*args: Any, **kwargs: Any) -> Any:
            frame = wire.dumps(
                {
                    "ok": True,
                    "callback": key,
                    "args": wire.to_plain(list(args)),
                    "kwargs": wire.to_plain(kwargs),
                    "stdout": "",
                }
            )
            if pure and frame in answers:
                return wire.from_plain(answers[frame])
            self.out.write(frame)
            reply = next(self._requests)
            if reply.get("op") != "return":
                raise RuntimeError(reply.get("message", "the checker refused the call"))
            if pure:
                answers[frame] = reply.get("value")
            return wire.from_plain(reply.get("value"))

        return call_checker

    def _object(self, key: Any) -> Any:
        if type(key) is not int or key not in self.objects:
            raise _Undefined(f"object {key!r} does not exist (any more)")
        return self.objects[key]

    def _target(self, target: dict) -> Any:
        if "__student__" in target:
            return self._student_function(target["__student__"])
        if "__object__" in target:
            method = target["method"]
            obj = self._object(target["__object__"])
            if not hasattr(obj, method):
                raise _Undefined(f"{type(obj).__name__} has no method {method}")
            return getattr(obj, method)
        module, name = target["__library__"].split(":")
        if not module.startswith("rlcourse.") or module not in sys.modules:
            raise _Undefined(f"library function {module}:{name} was not preloaded")
        return getattr(sys.modules[module], name)

    def call(self, request: dict) -> dict:
        fn = self._target(request["target"])
        args = wire.from_plain(request.get("args", []), self._token)
        kwargs = wire.from_plain(request.get("kwargs", {"__dict__": {}}), self._token)
        before = [copy.deepcopy(a) if isinstance(a, np.ndarray) else None for a in args]
        value = fn(*args, **kwargs)
        mutated = [
            i
            for i, (a, b) in enumerate(zip(args, before))
            if b is not None and not (a.shape == b.shape and np.array_equal(a, b, equal_nan=True))
        ]
        if request.get("keep"):  # the value stays here; the checker gets a handle to call its methods
            self.objects[len(self.objects)] = value
            return {"ok": True, "value": None, "object": len(self.objects) - 1, "mutated": mutated}
        return {"ok": True, "value": wire.to_plain(value), "mutated": mutated}

    def requests(self):
        """The checker's requests, one wire frame each, until it closes our stdin."""
        stdin = sys.stdin.buffer.raw if hasattr(sys.stdin.buffer, "raw") else sys.stdin.buffer
        while True:
            head = _read_exactly(stdin, wire.HEAD)
            if head is None:
                return
            yield wire.loads_payload(_read_exactly(stdin, wire.frame_length(head, 1 << 40)) or b"")

    def serve(self) -> None:
        self._requests = self.requests()  # shared with the callbacks, which read their replies from it
        for request in self._requests:
            try:
                answer = self.load(request) if request["op"] == "load" else self.call(request)
            except _Undefined as exc:
                answer = {"ok": False, "kind": "undefined", "message": str(exc)}
            except wire.WireError as exc:
                answer = {"ok": False, "kind": "wire", "message": f"returned {exc}"}
            except NotImplementedError as exc:
                answer = {
                    "ok": False,
                    "kind": "not_implemented",
                    "message": str(exc) or "not implemented yet",
                    "traceback": student_traceback(exc),
                }
            except MemoryError as exc:
                answer = {
                    "ok": False,
                    "kind": "memory",
                    "message": exception_line(exc) or "MemoryError",
                    "traceback": student_traceback(exc),
                }
            except SystemExit as exc:
                answer = {
                    "ok": False,
                    "kind": "exit",
                    "message": f"your code called sys.exit({exc.code!r}); return a value instead",
                }
            except BaseException as exc:
                answer = {
                    "ok": False,
                    "kind": "error",
                    "message": exception_line(exc),
                    "traceback": student_traceback(exc),
                }
            self.reply(answer)


def _read_exactly(stream, n: int) -> bytes | None:
    chunks, got = [], 0
    while got < n:
        chunk = stream.read(n - got)
        if not chunk:
            return None
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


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
