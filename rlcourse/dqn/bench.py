"""Benchmark of rlcourse.dqn: CartPole-v1 solved within 50 000 steps, beside stable-baselines3.

Protocol (the same for both agents): every ``EVAL_EVERY`` environment steps the greedy policy
plays ``EVAL_EPISODES`` CartPole-v1 episodes (vectorised, seed 10 000 + step); steps-to-solve is
the first evaluation step whose mean return is ≥ 475. Wall time is the training time of the
whole 50 000-step run with the evaluations excluded. stable-baselines3 runs its DQN with the
rl-baselines3-zoo CartPole-v1 hyperparameters (``hyperparams/dqn.yml``).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from rlcourse.bench import Figure
from rlcourse.dqn import DQNConfig, evaluate_greedy, train_dqn
from rlcourse.dqn.check import LEARNING_CONFIG, learning_check
from rlcourse.dqn.toy import overestimation_toy

SEEDS = (0, 1, 2, 3, 4)
TOTAL_STEPS = 50_000
EVAL_EVERY = 1_000
EVAL_EPISODES = 100
THRESHOLD = 475.0
TORCH_THREADS = 1  # measured: a 64×64 MLP on batches of 64 is dispatch-bound, 1 thread is fastest

# rl-baselines3-zoo, hyperparams/dqn.yml, CartPole-v1 ("Almost Tuned")
ZOO_CARTPOLE = dict(
    learning_rate=2.3e-3,
    batch_size=64,
    buffer_size=100_000,
    learning_starts=1000,
    gamma=0.99,
    target_update_interval=10,
    train_freq=256,
    gradient_steps=128,
    exploration_fraction=0.16,
    exploration_final_eps=0.04,
    policy_kwargs=dict(net_arch=[256, 256]),
)


def run_ours(
    seed: int, config: DQNConfig = LEARNING_CONFIG, eval_every: int = EVAL_EVERY, eval_episodes: int = EVAL_EPISODES
) -> dict:
    r = train_dqn(
        config, seed, eval_every=eval_every, eval_episodes=eval_episodes, solved_threshold=THRESHOLD, progress=False
    )
    return {"solved_step": r.solved_step, "train_seconds": r.train_seconds, "eval_returns": r.eval_returns, "result": r}


def run_sb3(
    seed: int, total_steps: int = TOTAL_STEPS, eval_every: int = EVAL_EVERY, eval_episodes: int = EVAL_EPISODES
) -> dict:
    """stable-baselines3 DQN with the zoo hyperparameters, evaluated by the same protocol."""
    import gymnasium as gym
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    class GreedyEval(BaseCallback):
        def __init__(self):
            super().__init__()
            self.steps, self.returns, self.seconds = [], [], 0.0

        def _on_step(self) -> bool:
            n = self.num_timesteps
            if n % eval_every == 0 or n == total_steps:
                t0 = time.perf_counter()
                q_net = self.model.q_net

                def q_values(obs):
                    with torch.no_grad():
                        return q_net(torch.as_tensor(obs)).numpy()

                self.returns.append(
                    float(evaluate_greedy(q_values, "CartPole-v1", eval_episodes, seed=10_000 + n).mean())
                )
                self.steps.append(n)
                self.seconds += time.perf_counter() - t0
            return True

    with torch.random.fork_rng(devices=[]):  # SB3 seeds torch's global RNG; keep ours intact
        model = DQN("MlpPolicy", gym.make("CartPole-v1"), seed=seed, verbose=0, **ZOO_CARTPOLE)
        callback = GreedyEval()
        start = time.perf_counter()
        model.learn(total_timesteps=total_steps, callback=callback)
        elapsed = time.perf_counter() - start
    returns = np.asarray(callback.returns)
    solved = [s for s, r in zip(callback.steps, returns) if r >= THRESHOLD]
    return {
        "solved_step": solved[0] if solved else None,
        "train_seconds": elapsed - callback.seconds,
        "eval_returns": returns,
    }


def _median_steps(runs: list[dict]) -> float:
    """Median steps-to-solve; an unsolved run counts as infinitely many steps."""
    return float(np.median([r["solved_step"] or np.inf for r in runs]))


def _per_seed(runs: list[dict]) -> str:
    return " ".join(str(r["solved_step"] or "-") for r in runs)


def run(quick: bool = False) -> list[Figure]:
    threads = torch.get_num_threads()
    torch.set_num_threads(TORCH_THREADS)
    try:
        return _run(quick)
    finally:
        torch.set_num_threads(threads)


def _run(quick: bool) -> list[Figure]:
    figures: list[Figure] = []
    toy = overestimation_toy((2, 8, 32), epsilon=1.0, gamma=0.99, n_samples=2_000 if quick else 50_000)
    figures.append(
        Figure(
            "overestimation toy, m=8: Monte Carlo bias of max",
            float(toy["single"][1]),
            goal=f"≈ {toy['analytic'][1]:.4f}",
            reference="γε(m−1)/(m+1), Thrun & Schwartz 1993",
            ok=bool(abs(toy["single"][1] - toy["analytic"][1]) < 4 * toy["se_single"][1]),
        )
    )
    figures.append(
        Figure(
            "overestimation toy, m=8: Monte Carlo bias of double estimator",
            float(toy["double"][1]),
            goal="≈ 0",
            reference="double Q-learning",
            ok=bool(abs(toy["double"][1]) < 4 * toy["se_double"][1]),
        )
    )
    if quick:
        cfg = LEARNING_CONFIG.with_(total_steps=2_000, hidden=(32, 32), gradient_steps=32, n_fixed_states=100)
        r = run_ours(0, cfg, eval_every=2_000, eval_episodes=10)
        figures.append(
            Figure(
                "quick: 2 000 steps (32×32 net), seed 0, greedy return (10 episodes)",
                float(r["eval_returns"][-1]),
                reference="random policy ≈ 22",
            )
        )
        figures.append(Figure("quick: 2 000 steps training time", r["train_seconds"], "s"))
        return figures

    # interleave the two agents seed by seed, so that both see the same load of the shared machine
    ours, sb3 = [], []
    for s in SEEDS:
        ours.append(run_ours(s))
        sb3.append(run_sb3(s))
    n_solved = sum(r["solved_step"] is not None for r in ours)
    worst = max(r["train_seconds"] for r in ours)
    figures += [
        Figure(
            f"rlcourse DQN: seeds solved (≥{THRESHOLD:g} over {EVAL_EPISODES} greedy episodes) "
            f"within {TOTAL_STEPS} steps",
            n_solved,
            f"of {len(SEEDS)}",
            "≥ 4",
            "NOTES.md: well-tuned DQN reaches the cap within 50 000 steps",
            n_solved >= 4,
        ),
        Figure(
            f"rlcourse DQN: median steps to solve (per seed: {_per_seed(ours)})",
            _median_steps(ours),
            "steps",
            "≤ 50000",
            ok=_median_steps(ours) <= TOTAL_STEPS,
        ),
        Figure(
            "rlcourse DQN: mean train wall time, 50 000 steps", float(np.mean([r["train_seconds"] for r in ours])), "s"
        ),
        Figure("rlcourse DQN: slowest seed, 50 000 steps, train wall time", worst, "s", "≤ 120", ok=worst <= 120),
    ]
    sb3_solved = sum(r["solved_step"] is not None for r in sb3)
    sample_ratio = _median_steps(sb3) / _median_steps(ours)
    speed_ratio = np.mean([r["train_seconds"] for r in sb3]) / np.mean([r["train_seconds"] for r in ours])
    figures += [
        Figure("SB3 DQN (zoo hyperparameters): seeds solved", sb3_solved, f"of {len(SEEDS)}"),
        Figure(f"SB3 DQN: median steps to solve (per seed: {_per_seed(sb3)})", _median_steps(sb3), "steps"),
        Figure("SB3 DQN: mean train wall time, 50 000 steps", float(np.mean([r["train_seconds"] for r in sb3])), "s"),
        Figure(
            "sample efficiency: SB3 median steps / ours",
            sample_ratio,
            "×",
            "≥ 1",
            "stable-baselines3 2.9.2 + rl-baselines3-zoo",
            bool(sample_ratio >= 1),
        ),
        Figure(
            "speed: SB3 mean wall time / ours",
            float(speed_ratio),
            "×",
            "≥ 2",
            "stable-baselines3 2.9.2 + rl-baselines3-zoo",
            bool(speed_ratio >= 2),
        ),
    ]
    check = learning_check()
    figures.append(
        Figure(
            "ex4 q6 learning check (reference pieces): seeds solved",
            check["n_solved"],
            f"of {check['n_seeds']}",
            "majority",
            ok=check["passed"],
        )
    )
    figures.append(Figure("ex4 q6 learning check: wall time, all seeds", check["seconds"], "s"))
    return figures
