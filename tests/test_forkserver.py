"""Student processes forked from a warm zygote: isolated from each other and from the zygote, and the
same verdicts as a fresh interpreter."""

import os
import signal
import sys

import pytest

from rlcourse.grading import forkserver
from rlcourse.grading.sandbox import Limits, LoadRequest, StudentError, StudentProcess
from rlcourse.studentlib import student_library

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the fork server is used on Linux only")

PRELOAD = ["numpy"]
LIBRARY = str(student_library())


def student(source: str, seconds: float = 10) -> StudentProcess:
    proc = StudentProcess(Limits(seconds=seconds, memory_mb=1024), preload=PRELOAD, library=LIBRARY)
    proc.load(LoadRequest(cells=[{"name": "answer", "source": source}], preload=PRELOAD))
    return proc


OPEN_FDS = "import os\n\ndef fds():\n    return sorted(int(f) for f in os.listdir('/proc/self/fd'))"


def test_children_are_forked_from_one_zygote_and_see_only_their_own_pipes():
    with student(OPEN_FDS) as a, student(OPEN_FDS) as b:
        zygote = forkserver.zygote_for(PRELOAD, LIBRARY, True)
        assert a.proc.pid != b.proc.pid
        assert os.getpgid(a.proc.pid) == a.proc.pid  # its own session: killed as a group
        # stdin, stdout, stderr, the answer pipe and the descriptor listdir itself opened: nothing of the
        # zygote's socket or of another student's pipes
        assert len(a.fds()) == 5 and len(b.fds()) == 5
        assert zygote.alive()


def test_state_does_not_leak_between_children():
    with student("import numpy as np\nnp.LEAK = 1\n\ndef leak():\n    return hasattr(np, 'LEAK')") as a:
        assert a.leak() is True
    with student("import numpy as np\n\ndef leak():\n    return hasattr(np, 'LEAK')") as b:
        assert b.leak() is False


def test_exit_status_and_signals_reach_the_checker():
    with student("import os\n\ndef stop():\n    os._exit(3)") as p:
        with pytest.raises(StudentError, match="exit status 3"):
            p.stop()
    with student("def spin():\n    while True:\n        pass", seconds=1) as p:
        with pytest.raises(StudentError) as err:
            p.spin()
        assert err.value.verdict == "timeout"
        assert p.proc.returncode == -signal.SIGKILL


def test_a_dead_zygote_is_replaced():
    with student("def one():\n    return 1") as p:
        assert p.one() == 1
    zygote = forkserver.zygote_for(PRELOAD, LIBRARY, True)
    os.killpg(zygote.proc.pid, signal.SIGKILL)
    zygote.proc.wait()
    with student("def two():\n    return 2") as p:
        assert p.two() == 2
    assert forkserver.zygote_for(PRELOAD, LIBRARY, True) is not zygote


def test_the_zygote_imports_what_the_set_up_cells_import():
    from rlcourse.grading.notebook import imported_modules

    cells = [
        {
            "source": "import numpy as np\nimport matplotlib.pyplot as plt\nfrom rlcourse import check\n"
            "from . import nothing\n%matplotlib inline"
        },
        {"source": "from rlcourse.input_space.mountain_car import learning_check\nimport numpy"},
    ]
    assert imported_modules(cells) == ["numpy", "matplotlib.pyplot", "rlcourse", "rlcourse.input_space.mountain_car"]


def test_a_module_that_fails_to_import_is_reported_by_the_child_not_the_zygote():
    preload = ["numpy", "no_such_module_for_rlcourse"]
    with StudentProcess(Limits(seconds=10, memory_mb=1024), preload=preload, library=LIBRARY) as p:
        with pytest.raises(StudentError, match="No module named 'no_such_module_for_rlcourse'"):
            p.load(
                LoadRequest(cells=[], trusted_cells=[{"name": "setup", "source": "import no_such_module_for_rlcourse"}])
            )
    with student("def one():\n    return 1") as p:
        assert p.one() == 1


def test_a_call_limit_stops_one_endless_call_but_not_a_slow_load():
    # the question may take 60 s, one call 1 s: an endless loop is stopped by the call's limit (its own message),
    # while loading the cells (imports, definitions) may take longer than one call
    proc = StudentProcess(Limits(seconds=60, call_seconds=1, memory_mb=1024), preload=PRELOAD, library=LIBRARY)
    with proc:
        proc.load(
            LoadRequest(
                cells=[
                    {
                        "name": "answer",
                        "source": "import time\ntime.sleep(1.5)\n\n"
                        "def spin():\n    while True:\n        pass\n\ndef one():\n    return 1",
                    }
                ],
                preload=PRELOAD,
            )
        )
        assert proc.one() == 1
        with pytest.raises(StudentError, match="one call of your code gave no answer within 1 s") as err:
            proc.spin()
        assert err.value.verdict == "timeout"


def test_overlapped_checker_work_keeps_the_protocol_in_step_when_it_raises():
    from rlcourse.grading.wire import student_ref

    with StudentProcess(
        Limits(seconds=30, memory_mb=1024), preload=PRELOAD + ["rlcourse.grading.probes"], library=LIBRARY
    ) as p:
        p.load(
            LoadRequest(
                cells=[{"name": "answer", "source": "def double(x):\n    return 2 * x"}],
                preload=PRELOAD + ["rlcourse.grading.probes"],
            )
        )
        done = []
        chain = "rlcourse.grading.probes:call_chain"
        assert p.run_overlapped(lambda: done.append(1), chain, [[student_ref("double"), [3]]]) == [6]
        assert done == [1]

        def fails():
            raise ValueError("the previous answer was wrong")

        with pytest.raises(ValueError, match="previous answer"):
            p.run_overlapped(fails, chain, [[student_ref("double"), [4]]])
        assert p.double(5) == 10  # its own answer, not the one left by the overlapped call
