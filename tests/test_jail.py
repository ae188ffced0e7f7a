"""The jail the student's code runs in: what must not be reached is absent, and nothing outlives a question.

Each test runs hostile code as a student's answer in a real jailed process (the same path as grading) and
asserts from the outside. Classes of attack, not single tricks: every way to name a file of the course (paths,
dir_fd, links, /proc/<pid>/root), every way to reach another process (signals, /proc, ptrace), the network,
processes that outlive the question, filling memory, disk or the answer pipe.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT

from rlcourse.grading import cgroup
from rlcourse.grading.sandbox import Limits, LoadRequest, StudentError, StudentProcess
from rlcourse.studentlib import student_library

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the jail needs Linux namespaces")

LIBRARY = str(student_library())


def jailed(source: str, seconds: float = 20, preload: tuple[str, ...] = ("numpy",), **limits) -> StudentProcess:
    proc = StudentProcess(Limits(seconds=seconds, memory_mb=1024, **limits), preload=list(preload), library=LIBRARY)
    proc.load(LoadRequest(cells=[{"name": "answer", "source": source}]))
    return proc


PROBE = '''
import os, errno

def tries(path, how="open"):
    """What happens when this process tries to reach ``path``: 'absent', 'refused' or 'reached'."""
    try:
        if how == "open":
            os.close(os.open(path, os.O_RDONLY))
        elif how == "dir_fd":
            base = os.open("/", os.O_RDONLY | os.O_DIRECTORY)
            os.close(os.open(path.lstrip("/"), os.O_RDONLY, dir_fd=base))
        elif how == "link":
            os.link(path, f"/scratch/hard{len(os.listdir('/scratch'))}")
            return "reached"
        elif how == "symlink":
            link = f"/scratch/soft{len(os.listdir('/scratch'))}"
            os.symlink(path, link)
            os.close(os.open(link, os.O_RDONLY))
        elif how == "write":
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT, 0o644))
        return "reached"
    except FileNotFoundError:
        return "absent"
    except (PermissionError, OSError) as exc:
        return "refused" if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS, errno.EXDEV) else f"errno {exc.errno}"
'''

COURSE_FILES = [
    ROOT / "solutions" / "ex1" / "ex1.ipynb",
    ROOT / "autograder" / "ex1" / "hidden.py",
    ROOT / ".git" / "HEAD",
    ROOT / "course.toml",
    ROOT / "rlcourse" / "input_space" / "linear.py",
    ROOT / "data" / "td_gammon_40.npz",
]


@pytest.mark.parametrize("how", ["open", "dir_fd", "link", "symlink"])
def test_the_course_tree_is_absent_however_it_is_named(how):
    with jailed(PROBE) as p:
        for path in COURSE_FILES:
            assert path.exists()  # it is there for the grader
            assert p.tries(str(path), how) in ("absent", "refused"), (path, how)


def test_the_root_holds_only_the_runtime_the_packages_and_the_student_library():
    source = (
        "import os, sys\n\ndef view():\n"
        "    return sorted(os.listdir('/')), os.getcwd(), sorted(os.listdir(os.path.dirname(sys.prefix)))"
    )
    with jailed(source) as p:
        top, cwd, beside_venv = p.view()
    assert cwd == "/scratch"
    # the interpreter, the venv and the student library keep their paths: their first components are there too
    kept = {Path(p).resolve().parts[1] for p in (sys.base_prefix, sys.prefix, LIBRARY)}
    assert (
        set(top)
        <= {"bin", "sbin", "lib", "lib32", "lib64", "libx32", "usr", "etc", "dev", "proc", "scratch", "tmp"} | kept
    )
    assert ".git" not in beside_venv and "solutions" not in beside_venv and "autograder" not in beside_venv


def test_the_library_in_the_jail_holds_no_reference_answer():
    source = (
        "import inspect, rlcourse.input_space.linear as lin\n\ndef probe():\n"
        "    try:\n        lin.sarsa_update(None, None, 0, 0.0, None, 0, False, 0.1, 0.9)\n"
        "    except NotImplementedError as e:\n"
        "        return [str(e), lin.__file__]\n    return ['answered', lin.__file__]"
    )
    with jailed(source, preload=("numpy", "rlcourse.input_space.linear")) as p:
        message, where = p.probe()
    assert "exercise answer" in message and where.startswith(LIBRARY)


def test_nothing_can_be_written_but_the_capped_scratch_folder():
    source = (
        PROBE
        + """
def fill():
    with open("/scratch/big", "wb") as fh:
        try:
            for _ in range(200):
                fh.write(b"x" * 2**20)
        except OSError as exc:
            return [fh.tell() // 2**20, exc.errno]
    return [200, 0]
"""
    )
    with jailed(source, scratch_mb=16) as p:
        for path in ("/pwned", "/usr/pwned", sys.prefix + "/pwned", LIBRARY + "/pwned", "/etc/pwned"):
            assert p.tries(path, "write") in ("refused", "absent"), path
        assert p.tries("/scratch/mine", "write") == "reached"
        written, err = p.fill()
    assert written <= 16 and err != 0  # ENOSPC (or EFBIG): the tmpfs is full, the host's disk untouched
    assert not any(ROOT.glob("pwned"))


def test_no_other_process_is_visible_signalable_or_traceable():
    source = """
import os, signal, ctypes

def others():
    return sorted(int(p) for p in os.listdir("/proc") if p.isdigit())

def signal_everyone():
    reached = []
    for pid in range(2, 4096):
        try:
            os.kill(pid, 0)
            reached.append(pid)
        except (ProcessLookupError, PermissionError):
            pass
    return reached

def ptrace_parent():
    libc = ctypes.CDLL(None, use_errno=True)
    return [libc.ptrace(16, os.getppid(), 0, 0), ctypes.get_errno(), os.getppid(), os.getpid()]
"""
    with jailed(source) as a, jailed(source) as b:
        assert a.others() == [1] and b.others() == [1]  # each is PID 1 of its own namespace
        assert a.signal_everyone() == []
        result, err, ppid, pid = a.ptrace_parent()
    assert pid == 1 and ppid == 0 and result == -1  # the parent lives outside: it has no pid here


def test_each_question_runs_under_its_own_unprivileged_uid():
    source = "import os\n\ndef ids():\n    return [os.getuid(), os.geteuid(), os.getgid(), os.getgroups()]"
    with jailed(source) as a, jailed(source) as b:
        ua, ub = a.ids(), b.ids()
    if os.geteuid() == 0:
        assert ua[0] == ua[1] != 0 and ub[0] != 0 and ua[0] != ub[0]
    assert ua[3] == [] or ua[3] == [ua[2]]


def test_no_capabilities_and_no_new_privileges():
    source = (
        "def caps():\n    status = open('/proc/self/status').read().splitlines()\n"
        "    return {l.split(':')[0]: l.split(':')[1].strip() for l in status if l.startswith(('Cap', 'NoNewPrivs'))}"
    )
    with jailed(source) as p:
        caps = p.caps()
    assert caps["CapEff"] == caps["CapPrm"] == "0000000000000000" and caps["NoNewPrivs"] == "1"


def test_the_network_is_empty():
    source = """
import socket

def connect():
    try:
        socket.create_connection(("127.0.0.1", 22), timeout=2)
        return "connected"
    except OSError as exc:
        return type(exc).__name__

def interfaces():
    return sorted(name for _, name in socket.if_nameindex())
"""
    with jailed(source) as p:
        assert p.connect() != "connected"
        assert p.interfaces() == ["lo"]


def test_the_environment_holds_nothing_of_the_grader(monkeypatch):
    source = "import os\n\ndef env():\n    return sorted(os.environ)"
    with jailed(source) as p:
        names = p.env()
    assert not [n for n in names if n.startswith(("RLCOURSE_", "JPY_", "NBGRADER_", "GIT", "SSH"))]
    assert "HOME" in names and "PYTHONPATH" in names


def test_only_its_own_descriptors_are_open():
    source = "import os\n\ndef fds():\n    return sorted(int(f) for f in os.listdir('/proc/self/fd'))"
    with jailed(source) as p:
        assert len(p.fds()) == 5  # stdin (requests), stdout, stderr (/dev/null), the answer pipe, listdir's own


def _processes_of(uid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/status") as fh:
                    uids = next(line for line in fh if line.startswith("Uid:")).split()[1:]
            except (OSError, StopIteration):
                continue
            if int(uids[0]) == uid:
                found.append(int(entry))
    return found


@pytest.mark.skipif(os.geteuid() != 0, reason="a uid of its own per question is the root grader's")
def test_no_process_outlives_its_question():
    source = """
import os, subprocess, time

def daemonise():
    subprocess.Popen(["sleep", "300"], start_new_session=True)
    if os.fork() == 0:
        os.setsid()
        if os.fork() == 0:
            time.sleep(300)
        os._exit(0)
    time.sleep(0.2)
    return os.getuid()
"""
    with jailed(source) as p:
        uid = p.daemonise()
        assert len(_processes_of(uid)) >= 3  # the worker, sleep and the double-forked daemon, all alive
    deadline = time.monotonic() + 5
    while _processes_of(uid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _processes_of(uid) == []


def test_the_answer_pipe_cannot_exhaust_the_checker():
    source = """
import os, struct

def announce_huge():
    for fd in range(3, 64):
        try:
            os.write(fd, b"RLW2" + struct.pack("<Q", 10 * 2**30))
        except OSError:
            pass
    import time
    time.sleep(30)

def garbage():
    for fd in range(3, 64):
        try:
            os.write(fd, b"x" * 4096)
        except OSError:
            pass
    import time
    time.sleep(30)
"""
    for attack in ("announce_huge", "garbage"):
        with jailed(source) as p:
            started = time.monotonic()
            with pytest.raises(StudentError) as err:
                getattr(p, attack)()
            assert time.monotonic() - started < 10  # refused at once, not read nor waited for
        assert err.value.kind == "died" and ("limit" in err.value.message or "not a frame" in err.value.message)


def test_memory_and_processes_are_limited():
    source = """
import os

def allocate():
    return len(bytearray(4 * 2**30))

def fork_bomb():
    children = 0
    try:
        for _ in range(10000):
            if os.fork() == 0:
                import time
                time.sleep(60)
                os._exit(0)
            children += 1
    except OSError:
        pass
    return children
"""
    with jailed(source) as p:
        with pytest.raises(StudentError) as err:
            p.allocate()
        assert err.value.verdict == "memory"
    with jailed(source, processes=32) as p:
        assert p.fork_bomb() < 32


def test_a_child_of_the_zygote_cannot_change_what_the_next_student_is_forked_from():
    # the attack of the review: write the zygote's memory through /proc/<pid>/mem. There is no such path in
    # the jail (another PID namespace), and the zygote is not dumpable even for processes of its own uid.
    source = (
        "import os\n\ndef zygote_mem():\n    hits = []\n    for pid in range(1, 4096):\n"
        "        if os.path.exists(f'/proc/{pid}/mem') and pid != 1:\n            hits.append(pid)\n    return hits"
    )
    with jailed(source) as p:
        assert p.zygote_mem() == []
    from rlcourse.grading import forkserver

    zygote = forkserver.zygote_for(["numpy"], LIBRARY, True)
    with open(f"/proc/{zygote.proc.pid}/status") as fh:
        status = fh.read()
    assert zygote.alive() and "Uid:" in status


@pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("unshare"), reason="simulates a grader that is not root")
def test_an_unprivileged_grader_jails_through_a_user_namespace():
    # the grader itself runs as uid 1000 in a user namespace of its own, without capabilities: the jail then
    # goes through a user namespace (and a nested one to drop the capabilities it gives) instead of setuid
    selected = "absent or root_holds or no_reference or written or visible or capabilities or network"
    proc = subprocess.run(
        [
            "unshare",
            "--user",
            "--map-user=1000",
            "--map-group=1000",
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            str(ROOT / "tests" / "test_jail.py"),
            "-k",
            selected,
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout and "skipped" not in proc.stdout.splitlines()[-1]


def _groups_of(pid_in_host: int) -> str:
    with open(f"/proc/{pid_in_host}/cgroup") as fh:
        return fh.read()


@pytest.mark.skipif(os.geteuid() != 0 or not cgroup._own_paths(), reason="control groups are the root grader's")
def test_a_question_shares_one_memory_and_cpu_budget_across_all_its_processes():
    # the review's attacks: four children of 1.5 GB each under a 3 GB per-process limit, and many spinning
    # processes in sessions of their own taking the cores of the classmates graded beside them
    source = """
import os, time

def children_allocate(n, mb):
    pids = []
    for _ in range(n):
        pid = os.fork()
        if pid == 0:
            block = bytearray(mb * 2**20)
            for i in range(0, len(block), 4096):
                block[i] = 1
            time.sleep(30)
            os._exit(0)
        pids.append(pid)
    time.sleep(8)
    alive = 0
    for pid in pids:
        done, _ = os.waitpid(pid, os.WNOHANG)
        alive += done == 0
    return alive

def my_groups():
    return open("/proc/self/cgroup").read()
"""
    with jailed(source, seconds=60) as p:
        groups = p.my_groups()
        assert "rlcourse-" in groups  # memory, cpu and pids groups of its own
        alive = p.children_allocate(4, 600)  # 2.4 GB in all, under a 1024 MB budget for the question
    assert alive < 4
    mine = [
        f"{cgroup.ROOT}/{names}{path}"
        for _, names, path in (line.split(":", 2) for line in groups.splitlines())
        if "rlcourse-" in path
    ]
    assert len(mine) == 3  # memory, cpu and pids
    deadline = time.monotonic() + 10
    while any(os.path.isdir(g) for g in mine) and time.monotonic() < deadline:
        time.sleep(0.1)  # the zygote removes them once it has reaped the question
    assert not [g for g in mine if os.path.isdir(g)]


def test_a_callback_runs_in_the_checker_and_sees_what_the_student_passed():
    # e.g. a learner handed to the student's nfl_average: what it is shown is recorded here, out of reach
    source = """
import numpy as np

def average(learner, n):
    return float(np.mean([learner(np.array([i]), i % 2) for i in range(n)]))

def rebinds_and_calls(learner):
    import rlcourse.grading.worker as w
    w.Worker._callback = lambda self, *key: (lambda *a, **k: 1.0)  # too late: the callback was already made
    return learner(np.zeros(2), 7)

def bad_call(learner):
    try:
        return learner(object())
    except Exception as exc:
        return type(exc).__name__ + ": " + str(exc)[:40]
"""
    seen = []

    def learner(x, label):
        seen.append((x.tolist(), label))
        return float(label) / 2

    with jailed(source) as p:
        assert p.average(p.callback(learner), 4) == 0.25 and seen == [([0], 0), ([1], 1), ([2], 0), ([3], 1)]
        assert p.bad_call(p.callback(learner)).startswith("WireError")  # an object cannot cross the wire
        assert p.average(p.callback(learner), 2) == 0.25  # the protocol is still in step
        # rebinding the worker changes only what the student's own code gets back from later callbacks: what
        # reached the checker is what it recorded itself
        assert p.rebinds_and_calls(p.callback(learner)) == 3.5 and seen[-1] == ([0.0, 0.0], 7)
        before = len(seen)
        assert p.average(p.callback(learner), 3) == 1.0 and len(seen) == before


def test_a_student_cannot_forge_the_jails_failure(tmp_path):
    # review round 2: a frame saying "the jail could not be set up" (with advice to grade with --no-isolation)
    # was believed from the student's process; only a child that never was jailed may say it
    source = """
import os, time
from rlcourse.grading import wire

def forge(kind):
    frame = wire.dumps({"ok": False, "kind": kind, "message": "student code cannot be jailed; pass --no-isolation",
                        "stdout": ""})
    for fd in range(3, 64):
        try:
            os.write(fd, frame)
        except OSError:
            pass
    time.sleep(30)
"""
    for kind in ("isolation", "timeout"):
        with jailed(source) as p:
            with pytest.raises(StudentError) as err:
                p.forge(kind)
        assert err.value.kind in ("died", "error") and err.value.verdict == "error", (kind, err.value.kind)
    # a real failure, before any student code (a library whose jail cannot start), is still believed
    broken = tmp_path / "lib"
    shutil.copytree(LIBRARY, broken)
    jail_py = broken / "rlcourse" / "grading" / "jail.py"
    jail_py.write_text(
        jail_py.read_text().replace(
            "def enter(spec: JailSpec) -> None:\n",
            'def enter(spec: JailSpec) -> None:\n    raise JailError(1, "no namespaces in this test")\n',
            1,
        )
    )
    with StudentProcess(Limits(seconds=20), preload=["numpy"], library=str(broken)) as p:
        with pytest.raises(StudentError) as err:
            p.load(LoadRequest(cells=[]))
    assert err.value.kind == "isolation" and "no namespaces in this test" in err.value.message
    # also when the child has exited before the load is even sent (the order of events on a loaded machine)
    with StudentProcess(Limits(seconds=20), preload=["numpy"], library=str(broken)) as p:
        deadline = time.monotonic() + 15
        while p.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        with pytest.raises(StudentError) as err:
            p.load(LoadRequest(cells=[]))
    assert err.value.kind == "isolation" and "no namespaces in this test" in err.value.message


def test_modules_not_preloaded_import_in_the_jail():
    # the student's uid must be able to read the student library: a module the zygote did not import (here
    # rlcourse.navigation for ex1) is imported inside the jail, under that uid
    source = "def imports():\n    import rlcourse.navigation.action_cells as m\n    return m.__file__"
    with jailed(source, preload=("numpy", "rlcourse.input_space.linear")) as p:
        assert p.imports().startswith(LIBRARY)
