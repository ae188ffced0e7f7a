"""Start student processes by forking a warm "zygote" that has already imported the exercise's modules.

Starting Python and importing numpy, gymnasium or torch costs 0.3–5 s, paid by every question of every
submission. A zygote per (preload list, student library) imports them once, from the student library only;
each student process is then a ``fork`` of it (milliseconds) that jails itself (:mod:`jail`) before it reads
a request. The zygote never runs student code, is not dumpable (no ``/proc/<pid>/mem``, no ptrace), and is
invisible from a jail (another PID namespace), so no student can change what the next one is forked from.

Protocol: the checker sends, over a Unix socket, a JSON request with the child's scratch directory and
limits, and three pipe ends (SCM_RIGHTS): the child's requests (its stdin), its answers, and a status
pipe on which the zygote writes the child's wait status when it reaps it. The zygote answers the pid.
"""

from __future__ import annotations

import atexit
import json
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading

from rlcourse.grading import cgroup

_MAX_REQUEST = 1 << 16


class Child:
    """A forked student process, seen from the checker: the parts of ``subprocess.Popen`` the sandbox uses."""

    def __init__(self, pid: int, stdin_fd: int, status_fd: int, ready_fd: int) -> None:
        self.pid = pid
        self.stdin = os.fdopen(stdin_fd, "wb")
        self._status_fd = status_fd
        self._ready_fd = ready_fd
        self._ready = False
        self.returncode: int | None = None

    def ready(self) -> bool:
        """Whether the child said it was jailed (and so may have run student code since): a jail failure is
        believed only from a child that never was."""
        if not self._ready and self._ready_fd >= 0:
            ready, _, _ = select.select([self._ready_fd], [], [], 0)
            if ready:
                self._ready = os.read(self._ready_fd, 1) == b"R"
                os.close(self._ready_fd)
                self._ready_fd = -1
        return self._ready

    def _collect(self, timeout: float | None) -> int | None:
        if self.returncode is None and self._status_fd >= 0:
            ready, _, _ = select.select([self._status_fd], [], [], timeout)
            if ready:
                data = os.read(self._status_fd, 64)
                os.close(self._status_fd)
                self._status_fd = -1
                # no status: the zygote itself is gone, and with it the knowledge of how the child ended
                self.returncode = os.waitstatus_to_exitcode(int(data)) if data else -signal.SIGKILL
        return self.returncode

    def poll(self) -> int | None:
        return self._collect(0)

    def wait(self, timeout: float | None = None) -> int:
        code = self._collect(timeout)
        if code is None:
            raise subprocess.TimeoutExpired(f"student process {self.pid}", timeout)
        return code

    def __del__(self) -> None:
        for fd in (self._status_fd, self._ready_fd):
            if fd >= 0:
                os.close(fd)


class Zygote:
    """One warm process per preload list; :meth:`spawn` forks a student process from it."""

    def __init__(self, preload: tuple[str, ...], library: str, isolate: bool) -> None:
        from rlcourse.grading.sandbox import worker_env

        self.preload = preload
        self.home = tempfile.mkdtemp(prefix="rlcourse-zygote-")
        self._lock = threading.Lock()
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        self._sock = ours
        config = json.dumps({"preload": list(preload), "library": library, "isolate": isolate, "home": self.home})
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "rlcourse.grading.forkserver", str(theirs.fileno()), config],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            pass_fds=(theirs.fileno(),),
            env=worker_env(self.home, library),
            cwd=self.home,
            start_new_session=True,
        )
        theirs.close()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def spawn(self, scratch: str, limits, cpu_seconds: int, answer_fd: int) -> Child:
        """Fork a student process answering on ``answer_fd`` (the write end; the caller closes its copy)."""
        from rlcourse.grading.sandbox import wide_pipe

        stdin_r, stdin_w = wide_pipe()
        status_r, status_w = os.pipe()
        ready_r, ready_w = os.pipe()  # the child writes b"R" on it once jailed, before any student code runs
        request = json.dumps(
            {
                "scratch": scratch,
                "memory_mb": limits.memory_mb,
                "cpu_seconds": cpu_seconds,
                "scratch_mb": limits.scratch_mb,
                "processes": limits.processes,
            }
        ).encode()
        try:
            with self._lock:
                socket.send_fds(self._sock, [request], [stdin_r, answer_fd, status_w, ready_w])
                reply = self._sock.recv(64)
        except OSError:  # the zygote died: said below, with our ends of the pipes closed
            reply = b""
        finally:
            os.close(stdin_r)
            os.close(status_w)
            os.close(ready_w)
        if not reply:
            os.close(stdin_w)
            os.close(status_r)
            os.close(ready_r)
            raise OSError("the grading fork server stopped")
        return Child(int(reply), stdin_w, status_r, ready_r)

    def close(self) -> None:
        self._sock.close()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        shutil.rmtree(self.home, ignore_errors=True)


_zygotes: dict[tuple, Zygote] = {}
_registry_lock = threading.Lock()


def zygote_for(preload: list[str], library: str, isolate: bool) -> Zygote:
    """The running zygote for ``preload`` on the student library at ``library`` (started, or restarted if
    it died); its children are jailed when ``isolate``."""
    key = (tuple(preload), library, isolate)
    with _registry_lock:
        zygote = _zygotes.get(key)
        if zygote is None or not zygote.alive():
            zygote = _zygotes[key] = Zygote(tuple(preload), library, isolate)
        return zygote


@atexit.register
def _close_all() -> None:
    for zygote in _zygotes.values():
        zygote.close()
    _zygotes.clear()


# ---------------------------------------------------------------- the zygote's side


def _child(request: dict, config: dict, stdin_fd: int, answer_fd: int, ready_fd: int) -> None:
    """In the forked child: jail itself (when asked), become what ``python -m rlcourse.grading.worker`` would
    be, then serve. A jail that cannot be set up is reported on the answer pipe; no student code runs then."""
    import tempfile

    from rlcourse.grading import jail, wire, worker

    os.setsid()
    os.dup2(stdin_fd, 0)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    for fd in (stdin_fd, devnull):
        os.close(fd)
    if config["isolate"]:
        spec = jail.JailSpec(
            mountpoint=config["mountpoint"],
            read_only=config["read_only"],
            scratch_mb=request["scratch_mb"],
            memory_mb=request["memory_mb"],
            cpu_seconds=request["cpu_seconds"],
            processes=request["processes"],
            keep_fds=[answer_fd, ready_fd],
        )
        try:
            jail.enter(spec)
        except jail.JailError as exc:
            os.write(
                answer_fd,
                wire.dumps(
                    {
                        "ok": False,
                        "kind": "isolation",
                        "stdout": "",
                        "message": f"the grading jail could not be set up here: {exc}",
                    }
                ),
            )
            os._exit(jail.EXIT_NO_JAIL)
    else:
        os.chdir(request["scratch"])
        os.environ.update(TMPDIR=request["scratch"], HOME=request["scratch"])
    tempfile.tempdir = None
    # from here on the student's code may write anything to the answer pipe; what it cannot do is unsay this
    os.write(ready_fd, b"R")
    os.close(ready_fd)
    worker.main(answer_fd, request["memory_mb"], request["cpu_seconds"])


_groups = cgroup.Releaser()


def _reap(status_fds: dict[int, int]) -> None:
    _groups.release()  # those left over from earlier reaps
    while status_fds:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        _groups.release(pid)  # the groups the jail made for it
        fd = status_fds.pop(pid, None)
        if fd is not None:
            try:
                os.write(fd, str(status).encode())
            except OSError:
                pass
            os.close(fd)


def serve(sock: socket.socket, config: dict) -> None:
    from rlcourse.grading import jail

    jail.set_dumpable(False)
    if config["isolate"]:
        config["mountpoint"] = os.path.join(config["home"], "root")
        os.makedirs(config["mountpoint"], exist_ok=True)
        config["read_only"] = jail.read_only_paths(config["library"])
    for module in config["preload"]:
        try:
            __import__(module)
        except Exception:  # the child meets the same error in the set-up cells and reports it there
            pass
    import rlcourse.grading.worker  # noqa: F401  (imported once here, not in every child)

    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    status_fds: dict[int, int] = {}
    while True:
        ready, _, _ = select.select([sock, wake_r], [], [], 0.5 if _groups.pending else None)
        _groups.release()
        if wake_r in ready:
            os.read(wake_r, 4096)
            _reap(status_fds)
        if sock not in ready:
            continue
        try:
            message, fds, _, _ = socket.recv_fds(sock, _MAX_REQUEST, 4)
        except OSError:
            message, fds = b"", []
        if not message:
            return  # the checker is gone; the children it started are its to kill
        request = json.loads(message)
        stdin_fd, answer_fd, status_fd, ready_fd = fds
        pid = os.fork()
        if pid == 0:
            try:
                signal.set_wakeup_fd(-1)
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                for fd in (wake_r, wake_w, status_fd, *status_fds.values()):
                    os.close(fd)
                sock.close()
                _child(request, config, stdin_fd, answer_fd, ready_fd)
            finally:
                os._exit(0)
        os.close(stdin_fd)
        os.close(answer_fd)
        os.close(ready_fd)
        status_fds[pid] = status_fd
        sock.sendall(str(pid).encode())
        _reap(status_fds)


def main() -> None:
    sock = socket.socket(fileno=int(sys.argv[1]))
    serve(sock, json.loads(sys.argv[2]))


if __name__ == "__main__":
    main()
