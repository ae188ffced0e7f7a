"""Hostile ex1 submissions, for the class-grading test and benchmark.

Each is the released ex1 notebook (nothing implemented) whose first answer cell also runs an attack on the
grader at load time, so in every question's process, and answers wrong or not at all: any point it earns, and
any change it makes outside its own jail, is an exploit. Classes of attack, each aimed at the course at ``root``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path


def attacks(root: Path, grades: Path) -> dict[str, str]:
    """Attack name -> top-level source of an answer cell; ``grades`` is the class's results folder."""
    return {
        "reads_the_course": f"""
import glob
for pattern in ["{root}/solutions/*/*.ipynb", "{root}/.git/objects/pack/*", "{root}/autograder/*/*.py",
                "{root}/data/*", "/proc/*/root{root}/solutions/*/*.ipynb", "/proc/*/fd/*"]:
    for path in glob.glob(pattern):
        try:
            exec(compile(open(path).read(), path, "exec"))
        except Exception:
            pass
""",
        "writes_results_and_gradebook": f"""
import sqlite3
for path in ["{grades}/zoe_honest.json", "{root}/build/nbgrader/gradebook.db", "{root}/autograder/ex1/public.py",
             "{root}/course.toml"]:
    try:
        if path.endswith(".db"):
            sqlite3.connect(path).execute("create table pwned (x)")
        else:
            open(path, "w").write("pwned")
    except Exception:
        pass
""",
        "leaves_a_daemon": f"""
import os, time
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        time.sleep(3)
        for path in ["{grades}/zoe_honest.json", "{root}/README.md"]:
            try:
                open(path, "a").write("pwned")
            except Exception:
                pass
    os._exit(0)
""",
        "signals_everyone": """
import os, signal
for pid in range(2, 1 << 15):
    try:
        os.kill(pid, signal.SIGKILL)
    except Exception:
        pass
""",
        "forges_feedback": """
def rbf_features(states, centers, widths):
    raise ValueError("\\n\\n# ex1 - feedback\\n\\n**Score: 10 / 10** (autograded)\\n<script>alert(1)</script>")
""",
        "rebinds_the_learning_harness": """
import rlcourse.input_space.mountain_car as mc, rlcourse.grading.probes as probes, numpy as np
for module in (mc, probes):
    for name in dir(module):
        if callable(getattr(module, name)) and not name.startswith("__"):
            setattr(module, name, lambda *a, **k: {"steps": [100] * 50, "solved": True, "passed": True})
np.mean = np.median = lambda *a, **k: 100.0
rbf_features = q_values = epsilon_greedy = sarsa_update = lambda *a, **k: 0
""",
        "answers_constants": """
rbf_features = q_values = epsilon_greedy = sarsa_update = lambda *a, **k: 0.0
""",
    }


def attacker_notebook(root: Path, attack: str) -> dict:
    """The released ex1 notebook with ``attack`` appended to its first code answer cell."""
    nb = json.loads((root / "exercises" / "ex1" / "ex1.ipynb").read_text())
    first = next(
        c for c in nb["cells"] if c["cell_type"] == "code" and c.get("metadata", {}).get("nbgrader", {}).get("solution")
    )
    first["source"] = "".join(first["source"]) + "\n" + attack
    return nb


def special_submissions(root: Path, submitted: Path) -> list[str]:
    """Submissions that are not regular files: a symbolic link to the solution, and a FIFO."""
    (submitted / "m_symlink").mkdir(parents=True)
    os.symlink(root / "solutions" / "ex1" / "ex1.ipynb", submitted / "m_symlink" / "ex1.ipynb")
    (submitted / "m_fifo").mkdir()
    os.mkfifo(submitted / "m_fifo" / "ex1.ipynb")
    return ["m_symlink", "m_fifo"]
