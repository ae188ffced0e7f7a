"""Isolation by absence: the world the student's code runs in holds no answer and no way to the grader.

:func:`enter` turns a freshly forked process into a jailed one, using Linux namespaces directly (no helper
binary, so it costs a fork and a dozen mounts, ~5 ms, instead of a new interpreter):

* a new mount namespace whose root is an empty tmpfs holding read-only binds of the Python runtime, the
  installed packages and the *student library* (:mod:`rlcourse.studentlib`: the library without any reference
  answer), a few device nodes and ``/etc`` files, a fresh ``/proc`` and a size-capped scratch tmpfs as the
  working directory. The course tree, ``.git``, ``solutions/``, ``autograder/``, ``build/``, other submissions,
  results and the gradebook are not hidden: they are not there;
* a new PID namespace (the student's process is its PID 1: every process it starts dies with it, and no
  process outside is visible, signalable or traceable), an empty network namespace, new IPC and UTS ones;
* an unprivileged identity: as root, a uid of its own per question (so two students never share a uid), else a
  user namespace; every capability dropped, ``no_new_privs`` set, the parent-death signal armed;
* resource limits: address space, CPU time, processes, open files, file size; no core dumps; and, where the
  grader may make control groups, one memory, CPU (one core) and process budget for the question's whole tree
  (:mod:`cgroup`).

The process that calls :func:`enter` forks: the parent stays outside the PID namespace only to wait for the
jailed child and end the way it ended (so the forking zygote reaps a status, and killing it kills the jail).
"""

from __future__ import annotations

import ctypes
import errno
import os
import resource
import signal
import sys
from dataclasses import dataclass, field

from rlcourse.grading import cgroup

CLONE_NEWNS, CLONE_NEWUTS, CLONE_NEWIPC = 0x00020000, 0x04000000, 0x08000000
CLONE_NEWUSER, CLONE_NEWPID, CLONE_NEWNET = 0x10000000, 0x20000000, 0x40000000
MS_RDONLY, MS_NOSUID, MS_NODEV, MS_NOEXEC = 0x1, 0x2, 0x4, 0x8
MS_REMOUNT, MS_BIND, MS_REC, MS_PRIVATE = 0x20, 0x1000, 0x4000, 0x40000
MNT_DETACH = 0x2
PR_SET_PDEATHSIG, PR_SET_DUMPABLE, PR_SET_NO_NEW_PRIVS = 1, 4, 38
SYS_PIVOT_ROOT = {"x86_64": 155, "aarch64": 41}
SYS_CAPSET = {"x86_64": 126, "aarch64": 91}
STUDENT_UID_BASE = 100_000  # + the intermediate process's pid: a uid no file and no other student has
INSIDE_UID = 1000  # the student's uid as seen inside a user namespace
DEVICES = ("null", "zero", "full", "random", "urandom")
ETC_FILES = ("ld.so.cache", "ld.so.conf", "ld.so.conf.d", "localtime", "nsswitch.conf", "fonts", "mime.types")
EXIT_NO_JAIL = 121  # the jail could not be set up: the grader's problem, never the student's


class JailError(OSError):
    """The isolation could not be set up here; the message names what is missing."""


@dataclass
class JailSpec:
    """What the jailed process may see and use."""

    mountpoint: str  # an empty directory of the zygote's, the new root is mounted over it
    read_only: list[str]  # host paths bound read-only at the same path (runtime, packages, library)
    scratch_mb: int = 64  # the scratch tmpfs (cwd, HOME, TMPDIR) and /dev/shm
    memory_mb: int = 3072  # address space
    cpu_seconds: int = 60
    processes: int = 64  # processes and threads of the student's uid
    open_files: int = 256
    file_mb: int = 64  # largest file written
    keep_fds: list[int] = field(default_factory=list)


_libc = ctypes.CDLL(None, use_errno=True)


def _check(result: int, what: str) -> None:
    if result != 0:
        err = ctypes.get_errno()
        raise JailError(err, f"{what}: {os.strerror(err)}")


def _unshare(flags: int) -> None:
    _check(_libc.unshare(flags), "unshare (Linux namespaces; in a container, allow user namespaces)")


def _mount(source: str | None, target: str, fstype: str | None, flags: int, data: str | None = None) -> None:
    enc = lambda s: s.encode() if s is not None else None
    _check(
        _libc.mount(enc(source), enc(target), enc(fstype), ctypes.c_ulong(flags), enc(data)),
        f"mount {source or fstype} on {target}",
    )


def _prctl(option: int, value: int) -> None:
    _check(_libc.prctl(option, ctypes.c_ulong(value), 0, 0, 0), f"prctl({option})")


def _syscall(table: dict[str, int], *args) -> int:
    number = table.get(os.uname().machine)
    if number is None:
        raise JailError(errno.ENOSYS, f"the jail does not know this processor ({os.uname().machine})")
    return _libc.syscall(number, *args)


def _write(path: str, text: str) -> None:
    with open(path, "w") as fh:
        fh.write(text)


def _bind_read_only(host: str, root: str) -> None:
    """``host`` appears at the same path under ``root``, read-only (symlinks are copied as symlinks)."""
    target = root + host
    os.makedirs(os.path.dirname(target), exist_ok=True)
    if os.path.islink(host):
        if not os.path.lexists(target):
            os.symlink(os.readlink(host), target)
        return
    if os.path.isdir(host):
        os.makedirs(target, exist_ok=True)
    elif not os.path.exists(target):
        open(target, "w").close()
    _mount(host, target, None, MS_BIND | MS_REC)
    # the remount keeps the flags the kernel locked on the original mount (nodev, nosuid, noexec)
    locked = os.statvfs(host).f_flag & (MS_NOSUID | MS_NODEV | MS_NOEXEC)
    _mount(None, target, None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID | MS_NODEV | locked)


def _build_root(spec: JailSpec, uid_option: str) -> None:
    root = spec.mountpoint
    _mount(None, "/", None, MS_REC | MS_PRIVATE)  # nothing we mount from here on reaches the host
    _mount("tmpfs", root, "tmpfs", MS_NOSUID | MS_NODEV, "size=1m,nr_inodes=4096,mode=0755")
    for path in spec.read_only:
        _bind_read_only(path, root)
    for top in ("bin", "sbin", "lib", "lib32", "lib64", "libx32"):  # merged-/usr links, or plain folders
        if os.path.lexists("/" + top) and not os.path.lexists(root + "/" + top):
            _bind_read_only("/" + top, root)
    for name in ETC_FILES:
        if os.path.exists("/etc/" + name):
            _bind_read_only("/etc/" + name, root)
    dev = root + "/dev"
    os.makedirs(dev)
    _mount("tmpfs", dev, "tmpfs", MS_NOSUID | MS_NOEXEC, "size=64k,nr_inodes=64,mode=0755")
    for name in DEVICES:
        open(f"{dev}/{name}", "w").close()
        _mount(f"/dev/{name}", f"{dev}/{name}", None, MS_BIND)
    for name, target in (
        ("fd", "/proc/self/fd"),
        ("stdin", "/proc/self/fd/0"),
        ("stdout", "/proc/self/fd/1"),
        ("stderr", "/proc/self/fd/2"),
    ):
        os.symlink(target, f"{dev}/{name}")
    os.makedirs(dev + "/shm")
    _mount(
        "tmpfs",
        dev + "/shm",
        "tmpfs",
        MS_NOSUID | MS_NODEV,
        f"size={spec.scratch_mb}m,nr_inodes=1024,mode=0700,{uid_option}",
    )
    scratch = root + "/scratch"
    os.makedirs(scratch)
    _mount(
        "tmpfs",
        scratch,
        "tmpfs",
        MS_NOSUID | MS_NODEV,
        f"size={spec.scratch_mb}m,nr_inodes=4096,mode=0700,{uid_option}",
    )
    if not os.path.lexists(root + "/tmp"):  # else a read-only path lives under /tmp; TMPDIR says /scratch
        os.symlink("/scratch", root + "/tmp")
    os.makedirs(root + "/proc")
    # before the host's /proc is gone: in a user namespace the kernel mounts a proc only beside a visible one
    _mount("proc", root + "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC)
    os.makedirs(root + "/.old")
    _check(_syscall(SYS_PIVOT_ROOT, root.encode(), (root + "/.old").encode()), "pivot_root")
    os.chdir("/")
    _check(_libc.umount2(b"/.old", MNT_DETACH), "umount the host's root")
    os.rmdir("/.old")
    _mount(None, "/", None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID | MS_NODEV)
    os.chdir("/scratch")


def _drop_capabilities() -> None:
    header = (ctypes.c_uint32 * 2)(0x20080522, 0)  # _LINUX_CAPABILITY_VERSION_3, this thread
    data = (ctypes.c_uint32 * 6)()  # effective, permitted, inheritable: all empty
    _check(_syscall(SYS_CAPSET, header, data), "capset")


def _become_student(as_root: bool, student_uid: int) -> None:
    if as_root:
        os.setgroups([])
        os.setresgid(student_uid, student_uid, student_uid)
        os.setresuid(student_uid, student_uid, student_uid)  # from uid 0 to another: every capability goes
    else:
        # a nested user namespace in which we are an ordinary uid (mapped to the one we had)
        _unshare(CLONE_NEWUSER)
        _write("/proc/self/setgroups", "deny")
        _write("/proc/self/uid_map", f"{INSIDE_UID} 0 1")
        _write("/proc/self/gid_map", f"{INSIDE_UID} 0 1")
    _drop_capabilities()
    _prctl(PR_SET_NO_NEW_PRIVS, 1)
    _prctl(PR_SET_PDEATHSIG, signal.SIGKILL)  # a change of identity disarmed it


def _limit(spec: JailSpec) -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # an over-large write fails instead of killing the process
    limits = {
        resource.RLIMIT_AS: spec.memory_mb * 2**20,
        resource.RLIMIT_CPU: spec.cpu_seconds,
        resource.RLIMIT_NPROC: spec.processes,
        resource.RLIMIT_NOFILE: spec.open_files,
        resource.RLIMIT_FSIZE: spec.file_mb * 2**20,
        resource.RLIMIT_CORE: 0,
    }
    for which, value in limits.items():
        resource.setrlimit(which, (value, value))


def _close_other_fds(keep: list[int]) -> None:
    low = 3
    for fd in sorted(set(keep)):
        if fd >= low:
            os.closerange(low, fd)
            low = fd + 1
    os.closerange(low, 1 << 16)


def _mirror(pid: int) -> None:
    """In the parent outside the jail: wait for the jailed child, then end the same way (never returns)."""
    while True:
        try:
            _, status = os.waitpid(pid, 0)
            break
        except InterruptedError:
            continue
    code = os.waitstatus_to_exitcode(status)
    if code < 0:
        signal.signal(-code, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
    os._exit(code & 0xFF)


def enter(spec: JailSpec) -> None:
    """Jail this (freshly forked, single-threaded) process; returns only in the jailed child.

    Raises :class:`JailError` (in whichever process met the failure) when the jail cannot be set up: the
    caller reports it and exits; student code never runs unjailed.
    """
    as_root = os.geteuid() == 0
    outside_uid, outside_gid = os.geteuid(), os.getegid()
    _close_other_fds(spec.keep_fds + [0, 1, 2])
    try:
        _prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if as_root:
            # the question's whole process tree shares one memory, CPU and process budget (removed by the
            # zygote when it reaps this process)
            cgroup.confine(spec.memory_mb, spec.processes)
            _unshare(CLONE_NEWNS | CLONE_NEWPID | CLONE_NEWNET | CLONE_NEWIPC | CLONE_NEWUTS)
        else:
            _unshare(CLONE_NEWUSER | CLONE_NEWNS | CLONE_NEWPID | CLONE_NEWNET | CLONE_NEWIPC | CLONE_NEWUTS)
            _write("/proc/self/setgroups", "deny")
            _write("/proc/self/uid_map", f"0 {outside_uid} 1")
            _write("/proc/self/gid_map", f"0 {outside_gid} 1")
    except JailError:
        raise
    except OSError as exc:
        raise JailError(exc.errno, f"writing the user namespace's maps: {exc}") from None
    student_uid = STUDENT_UID_BASE + os.getpid()
    pid = os.fork()
    if pid:
        for fd in {*spec.keep_fds, 0, 1, 2}:
            os.close(fd)
        _mirror(pid)
    try:
        _prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        _build_root(spec, f"uid={student_uid},gid={student_uid}" if as_root else "uid=0,gid=0")
        _libc.sethostname(b"jail", 4)
        _become_student(as_root, student_uid)
        _limit(spec)
    except JailError:
        raise
    except OSError as exc:
        raise JailError(exc.errno, f"building the jail's root: {exc}") from None
    os.environ.update(HOME="/scratch", TMPDIR="/scratch", USER="student")


def set_dumpable(dumpable: bool) -> None:
    """A process that is not dumpable cannot be traced nor its memory read by processes of the same uid."""
    if sys.platform == "linux":
        _prctl(PR_SET_DUMPABLE, int(dumpable))


def read_only_paths(library: str) -> list[str]:
    """What the jail shows of the host: the interpreter, the installed packages, the student library."""
    wanted = {os.path.realpath(p) for p in ("/usr", sys.base_prefix, sys.prefix, sys.exec_prefix, library)}
    for entry in sys.path:
        if entry and os.path.isdir(entry) and ("-packages" in entry or entry.startswith(sys.base_prefix)):
            wanted.add(os.path.realpath(entry))
    wanted.discard("/")
    # a path inside another one is bound with it
    ordered = sorted(wanted)
    return [p for i, p in enumerate(ordered) if not any(p.startswith(q.rstrip("/") + "/") for q in ordered[:i])]
