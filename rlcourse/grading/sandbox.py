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
from dataclasses import dataclass, field
from typing import Any

from rlcourse.grading import wire

# Verdicts, worst last: the verdict of a question is the worst of its checks'.
VERDICTS = ("pass", "fail", "error", "timeout", "memory")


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


@dataclass
class Limits:
    seconds: float = 30.0
    memory_mb: int = 3072


@dataclass
class LoadRequest:
    cells: list[dict]                      # [{"name": grade_id, "source": code}] written by the student
    trusted_cells: list[dict] = field(default_factory=list)  # the exercise's own set-up cells
    preload: list[str] = field(default_factory=list)         # modules to import before the sandbox closes
    withhold: list[str] = field(default_factory=list)        # "module:name" references to withhold
    protected: list[str] = field(default_factory=list)       # paths the student's code may not read


def _worker_env(scratch: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("RLCOURSE_", "JPY_", "NBGRADER_"))}
    env.update(TMPDIR=scratch, MPLBACKEND="Agg", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1", PYTHONHASHSEED="0")
    return env


def _start(limits: Limits, scratch: str, preload: list[str], answer_fd: int):
    """The student process: forked from a warm zygote where the OS forks safely (Linux), else a new
    interpreter. Either way it runs :func:`worker.main` with the same limits and sandbox."""
    cpu_seconds = int(limits.seconds) + 5
    if sys.platform == "linux" and os.environ.get("RLCOURSE_FORKSERVER", "1") != "0":
        from rlcourse.grading.forkserver import zygote_for

        try:
            return zygote_for(preload, _worker_env).spawn(scratch, limits.memory_mb, cpu_seconds, answer_fd)
        except OSError:
            pass  # no fork server (it could not start or died mid-request): a fresh interpreter instead
    cmd = [sys.executable, "-m", "rlcourse.grading.worker", str(answer_fd), str(limits.memory_mb), str(cpu_seconds)]
    return subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            pass_fds=(answer_fd,), cwd=scratch, env=_worker_env(scratch), start_new_session=True)


class StudentProcess:
    """One sandboxed process running one submission's code for one question."""

    def __init__(self, limits: Limits, preload: list[str] | None = None) -> None:
        self.limits = limits
        self.scratch = tempfile.mkdtemp(prefix="rlcourse-grade-")
        self.cell_errors: dict[str, str] = {}
        self.last_mutated: list[int] = []
        self.stdout = ""
        self._buffer = b""
        read_fd, write_fd = os.pipe()
        try:
            self.proc = _start(limits, self.scratch, list(preload or []), write_fd)
        finally:
            os.close(write_fd)
        self._read_fd = read_fd
        self._timed_out = False
        self.deadline = time.monotonic() + limits.seconds

    # -- protocol

    def _send(self, request: dict) -> dict:
        if self.proc.poll() is not None:
            raise self._death()
        try:
            self.proc.stdin.write(wire.dumps(request))
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            raise self._death() from None
        line = self._read_line()
        answer = wire.loads(line)
        self.stdout = answer.get("stdout", "")
        if not answer["ok"]:
            raise StudentError(answer["kind"], answer["message"], answer.get("traceback", ""))
        return answer

    def _read_line(self) -> bytes:
        while b"\n" not in self._buffer:
            remaining = self.deadline - time.monotonic()
            if remaining <= 0:
                self._timed_out = True
                self.kill()
                raise StudentError("timeout", f"no answer within the time limit of {self.limits.seconds:g} s "
                                              "(an endless loop, or far too slow)")
            ready, _, _ = select.select([self._read_fd], [], [], remaining)
            if not ready:
                continue
            chunk = os.read(self._read_fd, 1 << 20)
            if not chunk:
                raise self._death()
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line

    def _death(self) -> StudentError:
        try:
            code = self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.kill()
            code = self.proc.returncode
        if code == -signal.SIGKILL and not self._timed_out:
            return StudentError("memory", "the process running your code was killed, most likely for using "
                                          f"more than {self.limits.memory_mb} MB of memory")
        if code == -signal.SIGXCPU:
            return StudentError("timeout", "your code used more CPU time than allowed")
        how = f"signal {-code}" if code is not None and code < 0 else f"exit status {code}"
        return StudentError("died", f"the process running your code stopped ({how}); do not call os._exit, "
                                    "os.kill or exit the interpreter")

    # -- what the checks use

    def load(self, request: LoadRequest) -> None:
        answer = self._send({"op": "load", "cells": request.cells, "trusted_cells": request.trusted_cells,
                             "preload": request.preload, "withhold": request.withhold,
                             "protected": request.protected, "scratch": self.scratch})
        self.cell_errors = answer["cell_errors"]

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

    def _call(self, target: dict, args: tuple, kwargs: dict) -> Any:
        answer = self._send({"op": "call", "target": target, "args": wire.to_plain(list(args)),
                             "kwargs": wire.to_plain(kwargs)})
        self.last_mutated = answer["mutated"]
        return wire.from_plain(answer["value"])

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return lambda *args, **kwargs: self.call(name, *args, **kwargs)

    def kill(self) -> None:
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

    def __enter__(self) -> "StudentProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
