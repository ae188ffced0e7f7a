"""Benchmark of the fast CarRacing: observation throughput of our drawing vs gymnasium's ``state_pixels`` path,
measured side by side (alternating chunks in one process, so both see the same load), with and without frame
skip 4; physics-only steps/s; the pixel agreement with gymnasium's frames on a fixed action sequence. Then the
agents of lecture 07 beside their references: DDPG on Pendulum-v1 (:func:`~rlcourse.car_racing.ddpg.ddpg_pendulum_figures`)
and the genetic algorithm on CartPole-v1 (:func:`~rlcourse.car_racing.genetic.genetic_cartpole_figures`), the runs
whose curves ``python -m rlcourse.car_racing.results`` ships in data/car_racing/results.npz.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from gymnasium.envs.box2d.car_racing import CarRacing

from rlcourse.bench import Figure
from rlcourse.car_racing.env import CarRacingFast
from rlcourse.car_racing.wrappers import FrameSkip

GOAL_RATIO = 5.0


def _actions(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(-1, 1, n), rng.uniform(0, 1, n), rng.uniform(0, 0.2, n)].astype(np.float32)


def _seconds(env, actions) -> float:
    start = time.perf_counter()
    for a in actions:
        if env.step(a)[2]:
            env.reset()
    return time.perf_counter() - start


def side_by_side(envs: dict, n_steps: int, chunks: int = 5) -> dict:
    """Agent steps/s of each env, timed in alternating chunks of n_steps / chunks steps (same seed and actions)."""
    actions = _actions(n_steps)
    for env in envs.values():
        env.reset(seed=0)
        env.step(actions[0])  # warm-up (numba's compiled code loads on the first frame)
    seconds = dict.fromkeys(envs, 0.0)
    for part in np.array_split(actions, chunks):
        for name, env in envs.items():
            seconds[name] += _seconds(env, part)
    return {name: n_steps / s for name, s in seconds.items()}


def physics_steps_per_second(n_steps: int) -> float:
    env = CarRacingFast()
    env.reset(seed=0)
    env.render_observation = False  # the stale frame is returned: physics, rewards and bookkeeping only
    return n_steps / _seconds(env, _actions(n_steps))


def pixel_agreement(n_steps: int, seed: int = 3) -> np.ndarray:
    """|ours − gymnasium's| per value over the frames of one episode start (same seed and actions)."""
    ref, fast = CarRacing(), CarRacingFast()
    a, b = [ref.reset(seed=seed)[0]], [fast.reset(seed=seed)[0]]
    for action in _actions(n_steps):
        a.append(ref.step(action)[0])
        b.append(fast.step(action)[0])
    return np.abs(np.stack(a).astype(int) - np.stack(b).astype(int))


def run(quick: bool = False) -> list[Figure]:
    n = 40 if quick else 1500
    figures = []
    for skip in (1, 4):
        wrap = (lambda env: env) if skip == 1 else (lambda env: FrameSkip(env, skip))
        rates = side_by_side({"gymnasium": wrap(CarRacing()), "ours": wrap(CarRacingFast())}, n // skip)
        ratio = rates["ours"] / rates["gymnasium"]
        what = "agent steps/s" + ("" if skip == 1 else f" with frame skip {skip}")
        figures += [
            Figure(
                f"gymnasium CarRacing-v3 state_pixels, {what}",
                rates["gymnasium"],
                "steps/s",
                "-",
                "measured earlier on this machine: ~160 frames/s",
            ),
            Figure(f"CarRacingFast-v0, {what}", rates["ours"], "steps/s"),
            Figure(
                f"speed-up over gymnasium, {what}",
                ratio,
                "x",
                f">= {GOAL_RATIO:g}",
                "issue #16",
                None if quick else ratio >= GOAL_RATIO,
            ),
        ]
    figures.append(
        Figure(
            "physics only (no drawing), steps/s",
            physics_steps_per_second(n),
            "steps/s",
            "-",
            "measured earlier on this machine: ~13 800",
        )
    )
    diff = pixel_agreement(20 if quick else 300)
    figures += [
        Figure(
            "pixel values equal to gymnasium's (seed 3, random actions)",
            100 * (diff == 0).mean(),
            "%",
            ">= 95",
            "tests/test_car_racing.py",
            None if quick else (diff == 0).mean() >= 0.95,
        ),
        Figure(
            "pixel values within 8 levels of gymnasium's",
            100 * (diff <= 8).mean(),
            "%",
            ">= 99",
            "tests/test_car_racing.py",
            None if quick else (diff <= 8).mean() >= 0.99,
        ),
        Figure(
            "largest pixel difference (edges: sampling, gymnasium's anti-aliased outlines)",
            diff.max(),
            "levels",
            "<= 64",
            "tests/test_car_racing.py",
            None if quick else diff.max() <= 64,
        ),
    ]
    from rlcourse.car_racing.ddpg import ddpg_pendulum_figures
    from rlcourse.car_racing.genetic import genetic_cartpole_figures

    agents = ddpg_pendulum_figures(quick) + genetic_cartpole_figures(quick)
    return _well_formed(figures + agents + ([] if quick else shipped_agent_figures()))


def shipped_agent_figures(tracks: range = range(100)) -> list[Figure]:
    """The shipped pixel DQN (``data/car_racing/``) greedy on ``tracks`` (``reset(seed=k)``), beside the report."""
    import torch

    from rlcourse.car_racing.evaluate import greedy_returns
    from rlcourse.car_racing.train import load_agent, weights_path

    if not weights_path(0).is_file():
        return [Figure("shipped pixel DQN: not trained yet (rlcourse train car-racing)", float("nan"), "", ">= 900")]
    steps = torch.load(weights_path(0), weights_only=True)["steps"]
    returns = greedy_returns(load_agent(0), tracks)
    where = f"shipped pixel DQN after {steps:,} agent steps, greedy on {len(tracks)} fixed tracks (reset(seed=k))"
    return [
        Figure(f"{where}: mean return", returns.mean(), "", ">= 900",
               "report Table 6.3 (dropout 50 %): 906.67 over 100 random tracks", returns.mean() >= 900),
        Figure(f"{where}: standard deviation", returns.std(), "", "", "report Table 6.3: 23.6"),
        Figure(f"{where}: tracks with return >= 900", float((returns >= 900).sum()), "tracks"),
    ]  # fmt: skip


def _well_formed(figures: list[Figure]) -> list[Figure]:
    """Every value a Python float (numpy's integers are not ``int``). A GA seed whose fittest never scored 500 has no
    such generation (``genetic_cartpole_figures`` gives NaN; in the quick run's 5 generations it is the rule): it is
    reported as one past the last generation, and missed."""
    out = []
    for f in figures:
        value, ok = float(f.value), f.ok
        if np.isnan(value) and "first generation whose fittest scores 500 (of " in f.name:
            value, ok = float(f.name.rsplit("(of ", 1)[1].rstrip(")")) + 1, (None if ok is None else False)
        out.append(replace(f, value=value, ok=ok))
    return out
