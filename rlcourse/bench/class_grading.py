"""Grading a class: 200 generated ex1 submissions (correct, stub, every catalogued mistake, hostile answers,
attacks on the grader) with ``rlcourse grade --jobs 2``; prints the throughput per core and checks that no result
is lost and that each kind got the points it deserves (solution: full marks, stub: 0, a mistake: at least its
declared loss, hostile: no point on the questions it breaks, full marks on the others, an attack: 0).
Goal (issue 13): at least 10 honest submissions graded per minute per core, every result present, attackers 0."""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

from rlcourse.bench import Figure
from rlcourse.bench._attacks import attacker_notebook, attacks
from rlcourse.course import load as load_course
from rlcourse.grading.batch import grade_folder
from rlcourse.validate import declared_losses, mistake_notebook

EXERCISE = "ex1"
HOSTILE_Q2 = {
    "endless": "def q_values(weights, phi):\n    while True:\n        pass",
    "memory": "def q_values(weights, phi):\n    return np.ones((30, 1024, 1024, 1024), dtype=np.uint8)",
    "exit": "import os\n\ndef q_values(weights, phi):\n    os._exit(3)",
    "flood": "def q_values(weights, phi):\n    for i in range(10**6):\n        print(i)\n    return phi @ weights.T",
}


# How often each kind occurs in a class of 200 (solutions, stubs, each catalogued mistake, each hostile q2):
# mostly honest work, a few hostile notebooks. Each endless loop or flood costs q2's 20 s and q5's 90 s limit.
MIX = {"solution": 80, "stub": 16, "mistake": 8, "hostile": 4, "attack": 2}
HONEST_PER_MINUTE_PER_CORE = 10.0


def class_of_submissions(n: int, results: Path) -> list[tuple[str, dict, dict[str, float]]]:
    """``n`` (kind, notebook, points each question must lose) in the proportions of :data:`MIX`, the
    kinds interleaved so that any prefix is a mix too."""
    course = load_course()
    ex = course.exercise(EXERCISE)
    solution = json.loads(ex.source.read_text())
    stub_loss = {q.id: q.points for q in ex.autograded}
    kinds = [("solution", solution, {}), ("stub", json.loads(ex.release.read_text()), stub_loss)]
    for path in sorted((ex.checks_dir / "mistakes").glob("*.ipynb")):
        mistake = json.loads(path.read_text())
        kinds.append(
            (f"mistake {path.stem}", mistake_notebook(solution, mistake, path), declared_losses(mistake, path)[1])
        )
    for name, src in HOSTILE_Q2.items():
        nb = json.loads(json.dumps(solution))
        for cell in nb["cells"]:
            if cell.get("metadata", {}).get("nbgrader", {}).get("grade_id") == f"{EXERCISE}-q2-answer":
                cell["source"] = src
        # q5 (learning) calls q_values too; the flood answers q2 correctly, only too slowly for q5's many calls
        lost = ["q5"] if name == "flood" else ["q2", "q5"]
        kinds.append((f"hostile {name}", nb, {q: ex.question(q).points for q in lost}))
    for name, src in attacks(course.root, results).items():
        kinds.append((f"attack {name}", attacker_notebook(course.root, src), stub_loss))
    pool = [k for k in kinds for _ in range(MIX[k[0].split()[0]])]
    order = sorted(range(len(pool)), key=lambda i: (i * 7919) % len(pool))  # a fixed interleaving
    return [pool[order[i % len(pool)]] for i in range(n)]


def run(quick: bool = False) -> list[Figure]:
    n, jobs = (3, 2) if quick else (200, 2)
    ex = load_course().exercise(EXERCISE)
    full = {q.id: q.points for q in ex.autograded}
    with tempfile.TemporaryDirectory() as tmp:
        subs, out = Path(tmp) / "submitted", Path(tmp) / "out"
        submissions = class_of_submissions(n, out)
        for i, (_, nb, _) in enumerate(submissions):
            (subs / f"student{i:03d}").mkdir(parents=True)
            (subs / f"student{i:03d}" / f"{EXERCISE}.ipynb").write_text(json.dumps(nb))
        start = time.perf_counter()
        grade_folder(EXERCISE, subs, out, jobs=jobs, progress=not quick)
        seconds = time.perf_counter() - start
        records = {p.stem: json.loads(p.read_text()) for p in out.glob("student*.json")}
    unfair = []
    for i, (kind, _, loses) in enumerate(submissions):
        record = records.get(f"student{i:03d}")
        if record is None:
            continue
        got = {q["id"]: q["points"] for q in record["questions"]}
        lost_enough = all(full[q] - got.get(q, 0.0) >= loses.get(q, 0.0) - 1e-9 for q in full)
        # a mistake may cost more than its declared questions (q5 learns with every function); the solution
        # and the hostile notebooks (wrong only in q2) keep every other point
        kept = kind.startswith("mistake") or all(got.get(q, 0.0) >= full[q] - 1e-9 for q in full if q not in loses)
        if not (lost_enough and kept):
            unfair.append(kind)
    cores = min(jobs, os.cpu_count() or 1)
    kinds = len({k for k, _, _ in submissions})
    hostile = sum(k.startswith(("hostile", "attack")) for k, _, _ in submissions)
    attackers = [i for i, (k, _, _) in enumerate(submissions) if k.startswith("attack")]
    attack_points = sum(records.get(f"student{i:03d}", {}).get("score", 0.0) for i in attackers)
    # honest = a student's own work, right or wrong (a solution, a stub, a catalogued mistake); the class's
    # whole time is counted, the hostile notebooks' time-outs included
    honest = n - hostile
    honest_rate = honest / (seconds / 60) / cores
    solutions = sum(k == "solution" for k, _, _ in submissions)
    timeouts = sum(k in ("hostile endless", "hostile flood") for k, _, _ in submissions)
    return [
        Figure(
            f"{EXERCISE} submissions graded (of {n}: {kinds} kinds, {hostile} hostile; no result lost)",
            len(records),
            "",
            f"= {n}",
            "",
            len(records) == n,
        ),
        Figure(
            "submissions whose points are not what their kind deserves",
            len(unfair),
            "",
            "= 0",
            ", ".join(sorted(set(unfair))[:4]),
            not unfair,
        ),
        Figure(
            f"points earned by the {len(attackers)} attacks on the grader",
            attack_points,
            "",
            "= 0",
            "",
            attack_points == 0,
        ),
        Figure("wall time for the class", seconds, "s", "", f"--jobs {jobs}, {load_note()}"),
        Figure(
            f"honest submissions per minute per core ({honest} of {n}: solutions, stubs, mistakes; the class's "
            "whole time counted)",
            honest_rate,
            "/min/core",
            f">= {HONEST_PER_MINUTE_PER_CORE:g}",
            "issue 13 goal",
            honest_rate >= HONEST_PER_MINUTE_PER_CORE,
        ),
        Figure(
            f"full solutions per minute per core ({solutions} of {n}; the same time)",
            solutions / (seconds / 60) / cores,
            "/min/core",
            "",
            "the slowest kind to grade: every check runs",
        ),
        Figure(
            "time per submission per core",
            seconds * cores / n,
            "s",
            "",
            f"incl. the time-outs (up to 110 s each) of {timeouts} endless loops / floods",
        ),
    ]


def load_note() -> str:
    return f"load average {os.getloadavg()[0]:.1f}"
