"""Limits on a question's whole process tree: memory, CPU and processes together, through control groups.

Resource limits (setrlimit) hold per process: four children of 1.5 GB each pass a 3 GB address-space limit, and
64 spinning processes share the machine with the classmates graded beside them. A control group per question
caps the sum: memory (the kernel's OOM killer ends the question, a "memory" verdict), CPU time (at most one
core, whatever the question starts) and the number of processes.

Used where the grader may create control groups (root, cgroup v1 controllers as mounted here, e.g. in a
container): the group is made under the grader's own group of each controller and named by the pid of the
process it confines; :func:`release` removes it once that process has been reaped. Elsewhere (no permission, a
unified v2 hierarchy without delegation) :func:`confine` returns no group and the per-process limits remain.
"""

from __future__ import annotations

import os

ROOT = "/sys/fs/cgroup"
CONTROLLERS = ("memory", "cpu", "pids")
CPU_PERIOD_US = 100_000


def _own_paths() -> dict[str, str]:
    """Controller -> this process's group path, for the cgroup v1 controllers this machine mounts."""
    paths = {}
    try:
        with open("/proc/self/cgroup") as fh:
            for line in fh:
                _, names, path = line.rstrip("\n").split(":", 2)
                for name in names.split(","):
                    if name in CONTROLLERS and os.path.isdir(os.path.join(ROOT, name)):
                        paths[name] = path
    except OSError:
        pass
    return paths


def _group(controller: str, base: str, pid: int) -> str:
    return os.path.join(ROOT, controller, base.lstrip("/"), f"rlcourse-{pid}")


def _write(path: str, value: str) -> None:
    with open(path, "w") as fh:
        fh.write(value)


def confine(memory_mb: int, processes: int, cpus: float = 1.0) -> list[str]:
    """Move this process (and so everything it starts) into a new group per controller; returns the groups made.

    Call it in the process to confine, before it starts the student's code; a controller that cannot be used
    is skipped (the per-process limits still hold)."""
    pid, made = os.getpid(), []
    settings = {  # (file, value, whether the group is useless without it)
        "memory": [
            ("memory.limit_in_bytes", str(memory_mb * 2**20), True),
            ("memory.memsw.limit_in_bytes", str(memory_mb * 2**20), False),
        ],  # swap too, where accounted
        "cpu": [
            ("cpu.cfs_period_us", str(CPU_PERIOD_US), True),
            ("cpu.cfs_quota_us", str(int(cpus * CPU_PERIOD_US)), True),
        ],
        "pids": [("pids.max", str(processes), True)],
    }
    for controller, base in _own_paths().items():
        group = _group(controller, base, pid)
        try:
            os.mkdir(group)
        except OSError:
            continue
        made.append(group)
        try:
            for name, value, required in settings[controller]:
                try:
                    _write(os.path.join(group, name), value)
                except OSError:
                    if required:
                        raise
            _write(os.path.join(group, "cgroup.procs"), str(pid))
        except OSError:
            release_groups([group])
            made.remove(group)
    return made


def release_groups(groups: list[str]) -> list[str]:
    """Remove the empty ones of ``groups``; returns those still there (a process in them is still exiting)."""
    left = []
    for group in groups:
        try:
            os.rmdir(group)
        except FileNotFoundError:
            pass
        except OSError:
            left.append(group)
    return left


def _listdir(path: str) -> list[str]:
    try:
        return os.listdir(path)
    except OSError:
        return []


class Releaser:
    """Removes the groups of reaped processes, again later for those whose last process is still exiting
    (a question killed on time-out: its jailed PID 1 dies after the process the zygote reaps)."""

    def __init__(self) -> None:
        # groups an earlier zygote left (it was killed before its questions ended): removed once empty
        self.pending: list[str] = [
            os.path.join(ROOT, controller, base.lstrip("/"), name)
            for controller, base in _own_paths().items()
            for name in _listdir(os.path.join(ROOT, controller, base.lstrip("/")))
            if name.startswith("rlcourse-")
        ]

    def release(self, pid: int | None = None) -> None:
        if pid is not None:
            self.pending += [_group(controller, base, pid) for controller, base in _own_paths().items()]
        self.pending = release_groups(self.pending)
