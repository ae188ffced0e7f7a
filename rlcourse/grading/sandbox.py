"""The checker's side of a student process: start it with limits, send requests, enforce the deadline.

``StudentProcess`` is used by the checks as ``student.rbf_features(states, centers, widths)``: the call
runs in the student's process and the value comes back as plain data (see :mod:`wire`).
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rlcourse.grading import wire

try:
    import fcntl
except ImportError:  # Windows: a student's preview, without the jail
    fcntl = None

# The kinds of error a student's process may report; the checker decides time-outs, memory kills and deaths
# itself (a frame saying "timeout" is the student's own error), and a jail failure only from a never-jailed child.
STUDENT_KINDS = ("undefined", "wire", "not_implemented", "memory", "exit", "error", "isolation")

# Verdicts, worst last: the verdict of a question is the worst of its checks'.
VERDICTS = ("pass", "instructor", "fail", "error", "timeout", "memory")  # "instructor": decided by the
# instructor's grading only (a student bundle has no recorded answer for it); it counts neither way


class StudentError(Exception):
    """The student's code could not give an answer: ``kind`` says why (see :attr:`verdict`)."""

    def __init__(self, kind: str, message: str, traceback: str = "") -> None:
        super().__init__(message)
        self.kind, self.message, self.traceback = kind, message, traceback

    @property
    def verdict(self) -> str:
        return {"timeout": "timeout", "memory": "memory"}.get(self.kind, "error")

    @property
    def fatal(self) -> bool:
        """The process is gone: the question's remaining checks cannot run."""
        return self.kind in ("timeout", "memory", "died")


ANSWER_LIMIT = 64 * 2**20  # bytes of one answer; more is a verdict, not a memory blow-up of the checker
STDOUT_KEEP = 4000  # characters of what the student's code printed that the checker keeps


@dataclass
class Limits:
    seconds: float = 30.0
    call_seconds: float | None = None  # one call (a request's answer), e.g. to stop an endless loop early
    memory_mb: int = 3072
    scratch_mb: int = 64
    processes: int = 64


@dataclass
class LoadRequest:
    cells: list[dict]  # [{"name": grade_id, "source": code}] written by the student
    trusted_cells: list[dict] = field(default_factory=list)  # the exercise's own set-up cells
    preload: list[str] = field(default_factory=list)  # modules imported before the cells run


PIPE_BYTES = 1 << 20  # a request or answer of a few hundred KB (network weights, a batch) goes in one write


def wide_pipe() -> tuple[int, int]:
    """A pipe whose buffer holds PIPE_BYTES where the OS allows it (Linux), so large messages do not stall."""
    read_fd, write_fd = os.pipe()
    if fcntl is not None and hasattr(fcntl, "F_SETPIPE_SZ"):
        try:
            fcntl.fcntl(write_fd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        except OSError:  # above /proc/sys/fs/pipe-max-size for an unprivileged user: the default then
            pass
    return read_fd, write_fd


def worker_env(home: str, library: str) -> dict[str, str]:
    """The whole environment of a student process: nothing of the grader's own (tokens, paths) goes in."""
    keep = {
        k: os.environ[k] for k in ("PATH", "LANG", "LC_ALL", "OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if k in os.environ
    }
    return {
        **keep,
        "HOME": home,
        "TMPDIR": home,
        "PYTHONPATH": library,
        "MPLBACKEND": "Agg",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "NUMBA_NUM_THREADS": "1",
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYTHONHASHSEED": "0",
        "PYTHONNOUSERSITE": "1",
    }


def _start(limits: Limits, scratch: str, preload: list[str], library: str, isolate: bool, answer_fd: int):
    """The student process, forked from a warm zygote and jailed (Linux), or, unjailed, a new interpreter
    (the student's own preview elsewhere). Either way it runs :func:`worker.main` on the student library."""
    cpu_seconds = int(limits.seconds) + 5
    if sys.platform == "linux":
        from rlcourse.grading.forkserver import zygote_for

        try:
            return zygote_for(preload, library, isolate).spawn(scratch, limits, cpu_seconds, answer_fd)
        except OSError:
            if isolate:
                raise
            # no fork server (it could not start or died mid-request): a fresh interpreter instead
    cmd = [sys.executable, "-m", "rlcourse.grading.worker", str(answer_fd), str(limits.memory_mb), str(cpu_seconds)]
    return subprocess.Popen(
        cmd,
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        pass_fds=(answer_fd,),
        cwd=scratch,
        env=worker_env(scratch, library),
        start_new_session=True,
    )


class StudentProcess:
    """One process running one submission's code for one question, jailed unless ``isolate`` is False."""

    def __init__(self, limits: Limits, preload: list[str] | None = None, *, library: str, isolate: bool = True) -> None:
        self.limits = limits
        self.scratch = tempfile.mkdtemp(prefix="rlcourse-grade-")
        self.cell_errors: dict[str, str] = {}
        self.last_mutated: list[int] = []
        self._callbacks: list[Any] = []
        self.stdout = ""
        self._buffer = b""
        read_fd, write_fd = wide_pipe()
        try:
            self.proc = _start(limits, self.scratch, list(preload or []), library, isolate, write_fd)
        finally:
            os.close(write_fd)
        self._read_fd = read_fd
        self._timed_out = False
        # The time limit counts the time spent waiting for this process's answers (the load's and the calls'), not
        # the checker's own work between them: a reference computed here or a slow machine's import in a check
        # must not use up a student's time.
        self._used = 0.0
        self._deadline = self._wait_until = time.monotonic() + limits.seconds
        self._sent_at = time.monotonic()
        self._is_call = False
        self.longest_call = 0.0  # s, the longest wait for the answer to one call (the load not counted)

    # -- protocol

    def _write(self, message: dict) -> None:
        if self.proc.poll() is not None:
            raise self._last_words()
        self._is_call = message.get("op") != "load"
        self._sent_at = time.monotonic()
        self._deadline = self._sent_at + self.seconds_left()
        self._wait_until = (
            min(self._deadline, self._sent_at + self.limits.call_seconds)
            if self._is_call and self.limits.call_seconds is not None
            else self._deadline
        )
        try:
            self.proc.stdin.write(wire.dumps(message))
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            raise self._last_words() from None

    def _last_words(self) -> StudentError:
        """Why a process that exited before our request stopped: the answer it left in the pipe (a jail that failed
        says so before any student code runs, and on a loaded machine it may exit before the load is even sent),
        else its death."""
        try:
            self._answer()
        except StudentError as err:
            return err
        return self._death()

    def _receive(self) -> dict:
        try:
            head = self._read(wire.HEAD)
            answer = wire.loads_payload(self._read(wire.frame_length(head, ANSWER_LIMIT)))
            ok, stdout = answer.get("ok"), answer.get("stdout", "")
            if type(ok) is not bool or type(stdout) is not str:
                raise wire.WireError("an answer without its verdict")
        except wire.WireError as exc:
            self.kill()
            raise StudentError("died", f"the process running your code sent {exc}; it was stopped") from None
        waited = time.monotonic() - self._sent_at
        self._used += waited
        if self._is_call:
            self.longest_call = max(self.longest_call, waited)
        return answer

    def _send(self, request: dict) -> dict:
        self._write(request)
        return self._answer()

    def _answer(self) -> dict:
        """The answer to the request just written (the student's calls of our callbacks served meanwhile)."""
        answer = self._receive()
        while "callback" in answer:  # the student's code called one of ours: it runs here, on plain data
            self._write(self._run_callback(answer))
            answer = self._receive()
        ok, stdout = answer["ok"], answer["stdout"] if "stdout" in answer else ""
        self.stdout = stdout[:STDOUT_KEEP] + (" [...]" if len(stdout) > STDOUT_KEEP else "")
        if not ok:
            kind, message, trace = (
                f if type(f) is str else repr(f) for f in (answer.get(k, "") for k in ("kind", "message", "traceback"))
            )
            if kind == "isolation" and self._may_have_run_student_code():
                self.kill()  # a jail failure is said only by a child that never was jailed: this one was
                raise StudentError(
                    "died",
                    "the process running your code sent a message only the grader sends "
                    "(that its jail failed); it was stopped",
                )
            raise StudentError(kind if kind in STUDENT_KINDS else "error", message, trace)
        return answer

    def _may_have_run_student_code(self) -> bool:
        ready = getattr(self.proc, "ready", None)
        return ready is None or ready()  # a fresh interpreter is never jailed: no jail can have failed

    def _read(self, n: int) -> bytes:
        while len(self._buffer) < n:
            remaining = self._wait_until - time.monotonic()
            if remaining <= 0:
                self._timed_out = True
                self.kill()
                if self._wait_until < self._deadline:
                    raise StudentError(
                        "timeout",
                        f"one call of your code gave no answer within "
                        f"{self.limits.call_seconds:g} s (an endless loop, or far too "
                        "slow: the reference answers in a fraction of that)",
                    )
                raise StudentError(
                    "timeout",
                    f"no answer within the time limit of {self.limits.seconds:g} s (an endless loop, or far too slow)",
                )
            ready, _, _ = select.select([self._read_fd], [], [], remaining)
            if not ready:
                continue
            chunk = os.read(self._read_fd, 1 << 20)
            if not chunk:
                raise self._death()
            self._buffer += chunk
        data, self._buffer = self._buffer[:n], self._buffer[n:]
        return data

    def _death(self) -> StudentError:
        try:
            code = self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.kill()
            code = self.proc.returncode
        if code == -signal.SIGKILL and not self._timed_out:
            return StudentError(
                "memory",
                "the process running your code was killed, most likely for using "
                f"more than {self.limits.memory_mb} MB of memory",
            )
        if code == -signal.SIGXCPU:
            return StudentError("timeout", "your code used more CPU time than allowed")
        how = f"signal {-code}" if code is not None and code < 0 else f"exit status {code}"
        return StudentError(
            "died",
            f"the process running your code stopped ({how}); do not call os._exit, os.kill or exit the interpreter",
        )

    # -- what the checks use

    def seconds_left(self) -> float:
        """What is left of the question's time limit: the limit less the time spent waiting for answers so far."""
        return self.limits.seconds - self._used

    def load(self, request: LoadRequest) -> None:
        answer = self._send(
            {"op": "load", "cells": request.cells, "trusted_cells": request.trusted_cells, "preload": request.preload}
        )
        errors = answer.get("cell_errors")
        self.cell_errors = {str(k): str(v) for k, v in errors.items()} if type(errors) is dict else {}

    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Call the student's function ``name``; a missing one says which cell failed, if any."""
        try:
            return self._call({"__student__": name}, args, kwargs)
        except StudentError as err:
            if err.kind == "undefined" and self.cell_errors:
                broken = "; ".join(f"cell {c} raised {tb.splitlines()[-1]}" for c, tb in self.cell_errors.items())
                err.message += f" ({broken})"
            raise

    def run(self, target: str, *args: Any, **kwargs: Any) -> Any:
        """Run a library function ``module:name`` in the student's process (e.g. a training loop that
        takes the student's functions, passed as ``wire.student_ref(name)``)."""
        return self._call({"__library__": target}, args, kwargs)

    def run_overlapped(self, meanwhile: Callable[[], None], target: str, *args: Any, **kwargs: Any) -> Any:
        """:meth:`run`, with ``meanwhile()`` done here while the student's process computes (e.g. checking the
        previous answer against the reference): the two processes then use two cores. The answer is read
        even when ``meanwhile`` raises, so the next request gets its own answer; that exception wins."""
        self._write(self._request({"__library__": target}, args, kwargs))
        try:
            meanwhile()
        except BaseException:
            try:
                self._answer()
            except StudentError:
                pass
            raise
        return self._value(self._answer())

    def callback(self, fn: Any, pure: bool = False) -> dict:
        """``fn`` as an argument of a call: the student's code gets a function that calls ``fn`` *here*, in the
        checker, with plain data (so what it records or computes cannot be rebound by the student's code).
        ``pure``: the same arguments give the same value, so each distinct call crosses the wire once."""
        self._callbacks.append(fn)
        return {"__callback__": len(self._callbacks) - 1, "pure": pure}

    def _run_callback(self, request: dict) -> dict:
        key = request.get("callback")
        if type(key) is not int or not 0 <= key < len(self._callbacks):
            return {"op": "raise", "message": f"there is no callback {key!r}"}
        try:
            args = wire.from_plain(request.get("args", []))
            kwargs = wire.from_plain(request.get("kwargs", {"__dict__": {}}))
            if type(args) is not list or type(kwargs) is not dict:
                raise wire.WireError("a call without its arguments")
            return {"op": "return", "value": wire.to_plain(self._callbacks[key](*args, **kwargs))}
        except Exception as exc:  # the student's arguments were wrong: it is raised in their code
            return {"op": "raise", "message": f"{type(exc).__name__}: {exc}"}

    def instance(self, name: str, *args: Any, **kwargs: Any) -> StudentObject:
        """Construct the student's class ``name``; the object stays in the student's process."""
        answer = self._call({"__student__": name}, args, kwargs, keep=True)
        return StudentObject(self, answer["object"], name)

    @staticmethod
    def _request(target: dict, args: tuple, kwargs: dict, keep: bool = False) -> dict:
        request = {"op": "call", "target": target, "args": wire.to_plain(list(args)), "kwargs": wire.to_plain(kwargs)}
        if keep:
            request["keep"] = True
        return request

    def _call(self, target: dict, args: tuple, kwargs: dict, keep: bool = False) -> Any:
        answer = self._send(self._request(target, args, kwargs, keep))
        if keep:
            self._note_mutated(answer)
            if type(answer.get("object")) is not int:
                raise StudentError("wire", "returned no object")
            return answer
        return self._value(answer)

    def _note_mutated(self, answer: dict) -> None:
        mutated = answer.get("mutated", [])
        self.last_mutated = [i for i in mutated if type(i) is int] if type(mutated) is list else []

    def _value(self, answer: dict) -> Any:
        self._note_mutated(answer)
        try:
            return wire.from_plain(answer.get("value"))
        except wire.WireError as exc:
            raise StudentError("wire", f"returned {exc}") from None

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return lambda *args, **kwargs: self.call(name, *args, **kwargs)

    def kill(self) -> None:
        """End the student's process; in a jail, its PID 1 dies with it and so does every process it started."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait()

    def close(self) -> None:
        self.kill()
        if self.proc.stdin:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        os.close(self._read_fd)
        shutil.rmtree(self.scratch, ignore_errors=True)

    def __enter__(self) -> StudentProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class StudentObject:
    """A student's object living in the student's process: ``obj.add(...)`` calls its method there."""

    def __init__(self, student: StudentProcess, key: int, name: str) -> None:
        self._student, self._key, self._name = student, key, name

    def call(self, method: str, *args: Any, **kwargs: Any) -> Any:
        return self._student._call({"__object__": self._key, "method": method}, args, kwargs)

    def len(self) -> Any:
        return self.call("__len__")

    @property
    def ref(self) -> dict:
        """This object as an argument of another call (resolved in the student's process)."""
        return {"__object__": self._key}

    def __getattr__(self, method: str) -> Any:
        if method.startswith("_"):
            raise AttributeError(method)
        return lambda *args, **kwargs: self.call(method, *args, **kwargs)
