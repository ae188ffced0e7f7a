"""The ``rlcourse`` command: list, check, grade, validate, build, bench."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rlcourse.course import CourseError, Exercise
from rlcourse.course import load as load_course
from rlcourse.grading.notebook import NotebookError


def cmd_list(args: argparse.Namespace) -> int:
    course = load_course()
    print(course.name)
    print("\nExercises:")
    for ex in course.exercises:
        manual = sum(q.points for q in ex.questions if q.manual)
        extra = f" + {manual:g} by hand" if manual else ""
        print(f"  {ex.id}  {ex.title}  (part {ex.part}; {ex.max_score:g} points autograded{extra})")
        for q in ex.questions:
            kind = "manual" if q.manual else "auto"
            print(f"      {q.id}  {q.label}  {q.points:g} pt ({kind})")
    print("\nLectures:")
    for lec in course.lectures:
        print(f"  {lec.id}  {lec.title}  ({lec.notebook})")
    return 0


def notebook_to_check(exercise: Exercise, given: str | None) -> tuple[Path, str]:
    """The notebook ``rlcourse check`` grades, and the first line it prints: ``--notebook``, else the
    exercise's notebook in the current folder, else the course's copy (saying what was looked for)."""
    if given:
        return Path(given), f"Grading {given}"
    here = Path.cwd() / exercise.notebook
    if here.is_file() or here.is_symlink():
        return here, f"Grading {here} (the {exercise.notebook} in this folder)"
    return exercise.release, (
        f"Grading {exercise.release} (the course's copy: there is no {exercise.notebook} "
        "in this folder; give --notebook PATH to grade another file)"
    )


def cmd_check(args: argparse.Namespace) -> int:
    from rlcourse.grading.engine import check_jobs, grade_notebook
    from rlcourse.grading.report import exercise_report, progress_lines

    course = load_course(check_notebooks=False)
    if args.hidden and not course.exercise(args.exercise).checks_dir.joinpath("hidden.py").is_file():
        print(
            "error: --hidden needs the instructor's hidden checks; this copy of the course has only the public "
            "ones (run without --hidden)",
            file=sys.stderr,
        )
        return 2
    path, first_line = notebook_to_check(course.exercise(args.exercise), args.notebook)
    print(first_line, file=sys.stderr if args.json else sys.stdout, flush=True)
    try:
        with progress_lines(args.exercise, sys.stderr) as progress:
            result = grade_notebook(
                args.exercise,
                path,
                hidden=args.hidden,
                jobs=args.jobs or check_jobs(),
                questions=args.question,
                course=course,
                isolation="preferred",
                progress=progress,
            )
    except NotebookError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not result.isolated and not args.json:
        print(
            "note: graded without the jail (it needs Linux namespaces): a preview; the grade of record is "
            "recomputed by the instructor"
        )
    if args.json:
        print(json.dumps({"notebook": str(path), **result.to_dict(with_checks=True)}))
    else:
        print(exercise_report(result))
    return 0 if result.score >= result.max_score else 1


def cmd_grade(args: argparse.Namespace) -> int:
    from rlcourse.grading.batch import grade_folder

    return grade_folder(
        args.exercise,
        Path(args.submissions),
        Path(args.out) if args.out else None,
        jobs=args.jobs,
        force=args.force,
        progress=not args.no_progress,
        gradebook=Path(args.gradebook) if args.gradebook else None,
        isolation="off" if args.no_isolation else "required",
        roster=Path(args.roster) if args.roster else None,
    )


def instructor_only(command: str) -> int | None:
    """In the student bundle (no solutions, no hidden checks) an instructor's command says so and exits 2."""
    course = load_course(check_notebooks=False)
    if (course.root / "solutions").is_dir() and any(
        ex.checks_dir.joinpath("hidden.py").is_file() for ex in course.exercises
    ):
        return None
    print(
        f"error: `rlcourse {command}` is an instructor's command: this is the student bundle, which holds no "
        "solutions and no hidden checks; `rlcourse check exN` grades your notebook with the public checks",
        file=sys.stderr,
    )
    return 2


def cmd_validate(args: argparse.Namespace) -> int:
    from rlcourse.validate import validate

    refused = instructor_only("validate")
    if refused is not None:
        return refused
    return validate(args.exercises, solutions_only=args.solutions_only, standard_only=args.standard_only)


def cmd_build(args: argparse.Namespace) -> int:
    from rlcourse import build

    if args.what in ("exercises", "solutions", "release"):
        refused = instructor_only(f"build {args.what}")
        if refused is not None:
            return refused
    return build.main(
        args.what,
        check=args.check,
        out=Path(args.out) if args.out else None,
        exercises=args.exercises,
        with_solutions=args.with_solutions or [],
        lectures_from=Path(args.lectures_from) if args.lectures_from else None,
        force=args.force,
    )


def cmd_bench(args: argparse.Namespace) -> int:
    from rlcourse import bench

    names = [args.name] if args.name else bench.available()
    for name in names:
        figures = bench.run(name, quick=args.quick)
        print(bench.format_table(name, figures), flush=True)
        if args.json:  # one object per benchmark, right after its table
            print(bench.to_json(name, figures), flush=True)
    return 0


def cmd_train_td_gammon(args: argparse.Namespace) -> int:
    """Self-play TD(λ) exactly as the shipped net was trained (:func:`rlcourse.backgammon.train.train_stage`)."""
    from rlcourse.backgammon.train import train_stage

    problems = [
        msg
        for bad, msg in [
            (args.games < 1, f"--games must be at least 1 (got {args.games})"),
            (not args.alpha > 0, f"--alpha must be > 0 (got {args.alpha})"),
            (not 0 <= args.lam <= 1, f"--lam must be in [0, 1] (got {args.lam})"),
            (args.hidden < 1, f"--hidden must be at least 1 (got {args.hidden})"),
            (args.checkpoint_every < 0, f"--checkpoint-every must be >= 0 (got {args.checkpoint_every})"),
            (args.out.suffix != ".npz", f"--out must end in .npz (got {args.out})"),
            (not args.out.parent.is_dir(), f"--out: folder {args.out.parent} does not exist"),
        ]
        if bad
    ]
    if problems:
        for msg in problems:
            print(f"error: {msg}", file=sys.stderr)
        return 2
    try:
        summary = train_stage(
            args.out, args.games, args.seed, args.alpha, args.lam, args.hidden, args.init, args.checkpoint_every
        )
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(summary))
    return 0


def cmd_train_car_racing(args: argparse.Namespace) -> int:
    """One stage of the shipped pixel DQN (:func:`rlcourse.car_racing.train.train_stage`): resumes its checkpoint."""
    if args.steps < 1:
        print(f"error: --steps must be at least 1 (got {args.steps})", file=sys.stderr)
        return 2
    from rlcourse.car_racing.train import train_stage

    try:
        result = train_stage(args.seed, args.steps, progress=not args.no_progress)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    recent = result.episode_returns[-20:]
    print(json.dumps({"seed": result.seed, "steps": result.steps, "episodes": len(result.episode_returns),
                      "cpu_seconds": round(result.cpu_seconds), "last_20_training_returns": round(float(recent.mean()), 1)
                      if len(recent) else None}))  # fmt: skip
    return 0


def cmd_play_car_racing(args: argparse.Namespace) -> int:
    """One greedy episode of the shipped CarRacing agent, written as a GIF."""
    if args.out.suffix.lower() != ".gif":
        print(f"error: --out must end in .gif (got {args.out})", file=sys.stderr)
        return 2
    if not args.out.parent.is_dir():
        print(f"error: --out: folder {args.out.parent} does not exist", file=sys.stderr)
        return 2
    from rlcourse.car_racing.evaluate import write_gif
    from rlcourse.car_racing.train import load_agent

    try:
        net = load_agent(args.run)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    total = write_gif(net, args.seed, args.out)
    print(f"track {args.seed}: return {total:.1f}; episode written to {args.out}")
    return 0


def cmd_play_backgammon(args: argparse.Namespace) -> int:
    """A game in the terminal against a saved V-network (the shipped one by default)."""
    import numpy as np

    from rlcourse.backgammon.play import DEFAULT_NET, play_terminal
    from rlcourse.backgammon.vnet import VNet

    path = Path(args.net) if args.net else DEFAULT_NET
    if not path.is_file():
        print(f"error: no network at {path} (train one with `rlcourse train td-gammon`)", file=sys.stderr)
        return 2
    try:
        net = VNet.load(path)
    except (OSError, KeyError, ValueError) as exc:
        print(f"error: {path} is not a saved V-network ({exc})", file=sys.stderr)
        return 2
    seed = args.seed if args.seed is not None else int(np.random.SeedSequence().entropy % 2**32)
    print(f"net {path}, seed {seed} (replay this game with --seed {seed})")
    play_terminal(net, seed=seed)
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rlcourse", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    sub.add_parser("list", help="exercises and lectures with titles and points").set_defaults(fn=cmd_list)

    c = sub.add_parser("check", help="grade a notebook with the public checks")
    c.add_argument("exercise")
    c.add_argument(
        "--notebook",
        help="default: EXERCISE.ipynb in the current folder if there is one, else "
        "the course's exercises/EXERCISE/EXERCISE.ipynb",
    )
    c.add_argument("--question", nargs="+", metavar="QUESTION", help="only these questions (e.g. q2)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("--hidden", action="store_true", help="include hidden checks (instructors)")
    c.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="questions graded in parallel (default: 2 where the machine has 2 cores, else 1)",
    )
    c.set_defaults(fn=cmd_check)

    g = sub.add_parser("grade", help="grade SUBMISSIONS/<student>/EXERCISE.ipynb with public and hidden checks")
    g.add_argument("exercise")
    g.add_argument("submissions")
    g.add_argument("--out", help="results folder (default: build/grades/EXERCISE)")
    g.add_argument("--jobs", type=int, default=1, help="submissions graded in parallel")
    g.add_argument("--force", action="store_true", help="regrade submissions that did not change")
    g.add_argument(
        "--gradebook",
        metavar="WORK",
        help="nbgrader work folder (e.g. build/nbgrader) whose gradebook.db receives the points, "
        "and WORK/submitted/, WORK/autograded/ the notebooks, for grading the manual questions in "
        "formgrader; "
        "grades entered there are kept when this runs again",
    )
    g.add_argument(
        "--roster",
        metavar="CSV",
        help="with --gradebook: the students' names for formgrader, from a CSV whose first line is "
        "id,first_name,last_name[,email] (id = the student's folder name); every student with "
        "a submission needs a line",
    )
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.add_argument(
        "--no-isolation",
        action="store_true",
        help="grade without the jail where it cannot be set up (recorded in every result; not for a grade of record)",
    )
    g.set_defaults(fn=cmd_grade)

    v = sub.add_parser("validate", help="solution = full marks, stub = 0, every catalogued mistake caught")
    v.add_argument("exercises", nargs="*")
    v.add_argument("--solutions-only", action="store_true", help="only grade the reference solutions")
    v.add_argument(
        "--standard-only",
        action="store_true",
        help="only the standard mistakes: constant, zero and input-echoing answers must earn 0",
    )
    v.set_defaults(fn=cmd_validate)

    b = sub.add_parser("build", help="exercises | solutions | lectures | release")
    b.add_argument("what", choices=["exercises", "solutions", "lectures", "release"])
    b.add_argument("--check", action="store_true", help="exercises: fail if the committed copy is out of date")
    b.add_argument("--out", help="output folder (solutions, lectures, release)")
    b.add_argument(
        "--exercises",
        nargs="+",
        metavar="EXERCISE",
        help="release: only these exercises (the ones released so far; default all)",
    )
    b.add_argument(
        "--with-solutions",
        nargs="+",
        metavar="EXERCISE",
        help="release: add these exercises' solutions, and their references, after the deadline",
    )
    b.add_argument(
        "--lectures-from",
        metavar="DIR",
        help="release: executed lectures to ship (default build/lectures/ when current, else executed now)",
    )
    b.add_argument(
        "--force",
        action="store_true",
        help="release: replace a non-empty --out folder that `rlcourse build release` did not make",
    )
    b.set_defaults(fn=cmd_build)

    n = sub.add_parser("bench", help="run a benchmark (all when no NAME)")
    n.add_argument("name", nargs="?")
    n.add_argument("--json", action="store_true", help="end with one JSON object of figures")
    n.add_argument("--quick", action="store_true", help="small configuration (smoke test)")
    n.set_defaults(fn=cmd_bench)

    t = sub.add_parser("train", help="train a model (td-gammon, car-racing)").add_subparsers(
        dest="model", required=True
    )
    tg = t.add_parser("td-gammon", help="self-play TD(λ) for the 198-H-1 backgammon V-network")
    tg.add_argument("--games", type=int, required=True, help="self-play games")
    tg.add_argument("--seed", type=int, required=True, help="seeds the initial weights and the dice")
    tg.add_argument("--alpha", type=float, default=0.1, help="step size α (default 0.1)")
    tg.add_argument("--lam", type=float, default=0.7, help="trace decay λ (default 0.7)")
    tg.add_argument("--hidden", type=int, default=40, help="hidden units (default 40; ignored with --init)")
    tg.add_argument(
        "--init",
        type=Path,
        default=None,
        help="continue from this saved net (a further stage, e.g. with a smaller --alpha)",
    )
    tg.add_argument("--out", type=Path, default=Path("td_gammon.npz"), help="saved net (default td_gammon.npz)")
    tg.add_argument(
        "--checkpoint-every",
        type=int,
        default=0,
        help="save OUT_checkpoints/td_gammon_<games>.npz every K games (default 0: none)",
    )
    tg.set_defaults(fn=cmd_train_td_gammon)
    tc = t.add_parser("car-racing", help="the shipped pixel DQN on CarRacing, one resumable stage")
    tc.add_argument("--seed", type=int, default=0, help="the run (default 0); its checkpoint is build/car_racing/")
    tc.add_argument("--steps", type=int, required=True, help="agent steps this stage adds (it stops at an episode end)")
    tc.add_argument("--no-progress", action="store_true", help="no progress bar")
    tc.set_defaults(fn=cmd_train_car_racing)

    pl = sub.add_parser(
        "play", help="play: a game in the terminal (backgammon), an episode to a GIF (car-racing)"
    ).add_subparsers(dest="game", required=True)
    pc = pl.add_parser("car-racing", help="one episode of the shipped CarRacing agent, written as a GIF")
    pc.add_argument("--seed", type=int, default=0, help="the track: reset(seed=SEED) (default 0)")
    pc.add_argument("--run", type=int, default=0, help="which trained run (default 0: data/car_racing/dqn_seed0.pt)")
    pc.add_argument("--out", type=Path, default=Path("car_racing.gif"), help="the GIF (default car_racing.gif)")
    pc.set_defaults(fn=cmd_play_car_racing)
    pb = pl.add_parser("backgammon", help="you (X) against the shipped TD-Gammon net, its win estimate shown")
    pb.add_argument("--net", help="a saved net (default data/td_gammon_40.npz)")
    pb.add_argument("--seed", type=int, help="dice seed (default: a fresh one, printed)")
    pb.set_defaults(fn=cmd_play_backgammon)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.fn(args)
    except CourseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
