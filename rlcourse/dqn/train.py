"""A seeded DQN training loop with pluggable pieces, greedy evaluation and the max-Q metric."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

from rlcourse.dqn.core import (
    QNetwork,
    ReplayBuffer,
    batch_to_torch,
    dqn_loss,
    hard_update,
    linear_epsilon,
    polyak_update,
)


@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters; the defaults are the shipped CartPole-v1 configuration.

    It is the lecture's batch picture: play ``train_every`` = 256 steps with frozen networks,
    then ``gradient_steps`` = 128 replayed minibatch updates of w against θ_old, then θ_old ← w.
    The schedule follows rl-baselines3-zoo's CartPole-v1 DQN; the network is 128×128 instead
    of 256×256 (about half the compute) and the loss is the lecture's ½ δ² instead of Huber
    (gradient norm clipped at 10 as in the zoo). Steps to solve vary a lot from seed to seed
    (6 000 to 40 000 for equivalent settings), so compare configurations over many seeds.
    """

    env_id: str = "CartPole-v1"
    max_episode_steps: int | None = None  # None: the registered time limit (500 for CartPole-v1)
    total_steps: int = 50_000
    hidden: tuple[int, ...] = (128, 128)
    lr: float = 2.3e-3
    gamma: float = 0.99
    batch_size: int = 64
    buffer_capacity: int = 10_000  # smaller than the run: a full buffer must overwrite
    learning_starts: int = 1_000
    train_every: int = 256  # env steps between training phases
    gradient_steps: int = 128  # minibatch updates per training phase
    target_update_every: int = 256  # env steps between hard updates θ_old ← w (when tau == 1)
    tau: float = 1.0  # < 1: Polyak update after every gradient step instead
    eps_start: float = 1.0
    eps_end: float = 0.04
    eps_duration: int = 8_000
    double: bool = False
    huber: bool = False  # ½ squared TD error, the lecture's E; measured faster than Huber
    max_grad_norm: float | None = 10.0
    use_target_network: bool = True  # False: targets from the online network itself
    truncation_bootstraps: bool = True  # False: the classic bug, time limit stored as terminal
    n_fixed_states: int = 500  # states for the average max-Q metric (report §4.2)
    log_every: int = 1_000

    def with_(self, **changes) -> DQNConfig:
        return replace(self, **changes)


@dataclass
class TrainResult:
    config: DQNConfig
    seed: int
    episode_returns: np.ndarray  # return of each finished training episode
    episode_end_steps: np.ndarray  # env step at which it finished
    loss_steps: np.ndarray  # env step of each logged (window-averaged) loss
    losses: np.ndarray
    q_steps: np.ndarray  # env step of each average-max-Q measurement
    mean_max_q: np.ndarray  # (1/n) Σ_s max_a Q(s, a) over the fixed states
    eval_steps: np.ndarray  # env step of each greedy evaluation
    eval_returns: np.ndarray  # mean greedy return over the evaluation episodes
    solved_step: int | None  # first evaluation step with mean greedy return ≥ threshold
    train_seconds: float  # wall time of the loop without the evaluations
    eval_seconds: float
    q_net: QNetwork | None = field(default=None, repr=False)

    def summary(self) -> dict:
        return {
            "seed": self.seed,
            "solved_step": self.solved_step,
            "final_eval": float(self.eval_returns[-1]) if len(self.eval_returns) else None,
            "best_eval": float(self.eval_returns.max()) if len(self.eval_returns) else None,
            "train_seconds": self.train_seconds,
            "eval_seconds": self.eval_seconds,
        }


# --------------------------------------------------------------------------------------------
# Evaluation
# --------------------------------------------------------------------------------------------
def evaluate_greedy(
    q_values: Callable[[np.ndarray], np.ndarray], env_id: str = "CartPole-v1", n_episodes: int = 100, seed: int = 0
) -> np.ndarray:
    """Returns of ``n_episodes`` greedy episodes a = argmax_a Q(s, a), run side by side.

    ``q_values`` maps a (n, obs_dim) float32 array to (n, n_actions). Environments with a numpy
    vector implementation (CartPole) step all episodes at once; each episode counts until its
    first termination or truncation.
    """
    mode = "vector_entry_point" if gym.spec(env_id).vector_entry_point else "sync"
    envs = gym.make_vec(env_id, num_envs=n_episodes, vectorization_mode=mode)
    obs, _ = envs.reset(seed=seed)
    returns = np.zeros(n_episodes)
    alive = np.ones(n_episodes, dtype=bool)
    while alive.any():
        actions = np.argmax(q_values(np.asarray(obs, dtype=np.float32)), axis=1)
        obs, reward, terminated, truncated, _ = envs.step(actions)
        returns += reward * alive
        alive &= ~(terminated | truncated)
    envs.close()
    return returns


def torch_q_values(q_net: torch.nn.Module) -> Callable[[np.ndarray], np.ndarray]:
    """Wrap any torch Q-network as a numpy function (n, obs_dim) → (n, n_actions)."""

    def q_values(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return q_net(torch.as_tensor(obs)).numpy()

    return q_values


def collect_fixed_states(env_id: str, n_states: int, seed: int) -> np.ndarray:
    """States visited by a uniformly random policy, fixed before training (Mnih et al. 2015)."""
    env = gym.make(env_id)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    states = np.empty((n_states, *env.observation_space.shape), dtype=np.float32)
    for i in range(n_states):
        states[i] = obs
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
        if terminated or truncated:
            obs, _ = env.reset()
    env.close()
    return states


# --------------------------------------------------------------------------------------------
# Training
# --------------------------------------------------------------------------------------------
def make_networks(obs_dim: int, n_actions: int, config: DQNConfig, seed: int):
    """Online and target Q-networks, initialised from ``seed`` without touching torch's global RNG."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        q_net = QNetwork(obs_dim, n_actions, config.hidden)
        target_net = QNetwork(obs_dim, n_actions, config.hidden)
    target_net.load_state_dict(q_net.state_dict())
    target_net.requires_grad_(False)
    return q_net, target_net


def train_dqn(
    config: DQNConfig = DQNConfig(),
    seed: int = 0,
    *,
    buffer_cls=ReplayBuffer,
    loss_fn=None,
    epsilon_fn=linear_epsilon,
    eval_every: int = 2_500,
    eval_episodes: int = 100,
    solved_threshold: float = 475.0,
    stop_when_solved: bool = False,
    time_limit: float | None = None,
    progress: bool = True,
) -> TrainResult:
    """Deep Q-learning with replay and a target network; every piece can be swapped.

    Per env step: a ~ ε-greedy(Q(s, ·|w)), store (s, a, r, s', terminated) — a time-limit
    truncation is stored as NOT terminal, so its target still bootstraps — and every
    ``train_every`` steps do ``gradient_steps`` minibatch updates w ← w − α ∇_w E(w), with
    E from ``loss_fn(q_net, target_net, batch, gamma)`` (default :func:`dqn_loss`). The target
    network θ_old is overwritten by w every ``target_update_every`` steps (or Polyak-averaged).
    ``buffer_cls(capacity, obs_dim, seed)`` and ``epsilon_fn(step, start, end, duration)`` follow
    the exercise's signatures. The greedy policy is evaluated every ``eval_every`` steps on
    ``eval_episodes`` episodes; their time is excluded from ``train_seconds``.
    """
    cfg = config
    if loss_fn is None:

        def loss_fn(q, t, b, g):
            return dqn_loss(q, t, b, g, double=cfg.double, huber=cfg.huber)

    seeds = np.random.SeedSequence(seed).generate_state(4)
    env = gym.make(cfg.env_id, max_episode_steps=cfg.max_episode_steps)
    obs_dim, n_actions = env.observation_space.shape[0], int(env.action_space.n)
    q_net, target_net = make_networks(obs_dim, n_actions, cfg, int(seeds[0]))
    if not cfg.use_target_network:
        target_net = q_net  # the bootstrap target moves with every update
    optimizer = torch.optim.Adam(q_net.parameters(), lr=cfg.lr, fused=True)
    buffer = buffer_cls(cfg.buffer_capacity, obs_dim, int(seeds[1]))
    rng = np.random.default_rng(seeds[2])
    fixed_states = torch.as_tensor(collect_fixed_states(cfg.env_id, cfg.n_fixed_states, int(seeds[3])))
    q_values = q_net.numpy_policy()

    log = {k: [] for k in ("ret", "ret_step", "loss", "loss_step", "q", "q_step", "ev", "ev_step")}
    loss_window: list[torch.Tensor] = []
    solved_step, eval_seconds = None, 0.0
    obs, _ = env.reset(seed=int(seeds[2]))
    episode_return = 0.0
    start = time.perf_counter()
    bar = tqdm(total=cfg.total_steps, disable=not progress, desc=f"DQN seed {seed}", leave=False)

    for step in range(1, cfg.total_steps + 1):
        eps = epsilon_fn(step - 1, cfg.eps_start, cfg.eps_end, cfg.eps_duration)
        if rng.random() < eps:
            action = int(rng.integers(n_actions))
        else:
            action = int(np.argmax(q_values(obs)))
        next_obs, reward, terminated, truncated, _ = env.step(action)
        done_for_target = terminated or (truncated and not cfg.truncation_bootstraps)
        buffer.push(obs, action, float(reward), next_obs, bool(done_for_target))
        episode_return += reward
        obs = next_obs
        if terminated or truncated:
            log["ret"].append(episode_return)
            log["ret_step"].append(step)
            episode_return = 0.0
            obs, _ = env.reset()

        if step >= cfg.learning_starts and step % cfg.train_every == 0:
            for _ in range(cfg.gradient_steps):
                batch = batch_to_torch(buffer.sample(cfg.batch_size))
                loss = loss_fn(q_net, target_net, batch, cfg.gamma)
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                if cfg.max_grad_norm is not None:
                    torch.nn.utils.clip_grad_norm_(q_net.parameters(), cfg.max_grad_norm)
                optimizer.step()
                loss_window.append(loss.detach())
                if cfg.use_target_network and cfg.tau < 1.0:
                    polyak_update(target_net, q_net, cfg.tau)
        if cfg.use_target_network and cfg.tau >= 1.0 and step % cfg.target_update_every == 0:
            hard_update(target_net, q_net)

        if step % cfg.log_every == 0:
            with torch.no_grad():
                log["q"].append(float(q_net(fixed_states).amax(dim=1).mean()))
            log["q_step"].append(step)
            if loss_window:
                log["loss"].append(float(torch.stack(loss_window).mean()))
                log["loss_step"].append(step)
                loss_window.clear()
            bar.update(cfg.log_every)
        if step % eval_every == 0 or step == cfg.total_steps:
            t0 = time.perf_counter()
            mean_return = float(
                evaluate_greedy(torch_q_values(q_net), cfg.env_id, eval_episodes, seed=10_000 + step).mean()
            )
            eval_seconds += time.perf_counter() - t0
            log["ev"].append(mean_return)
            log["ev_step"].append(step)
            bar.set_postfix(greedy=f"{mean_return:.0f}", eps=f"{eps:.2f}")
            if solved_step is None and mean_return >= solved_threshold:
                solved_step = step
                if stop_when_solved:
                    break
            if time_limit is not None and time.perf_counter() - start > time_limit:
                break
    bar.close()
    env.close()
    train_seconds = time.perf_counter() - start - eval_seconds
    arr = {k: np.asarray(v) for k, v in log.items()}
    return TrainResult(
        cfg,
        seed,
        arr["ret"],
        arr["ret_step"],
        arr["loss_step"],
        arr["loss"],
        arr["q_step"],
        arr["q"],
        arr["ev_step"],
        arr["ev"],
        solved_step,
        train_seconds,
        eval_seconds,
        q_net,
    )


def run_seeds(config: DQNConfig, seeds, **kwargs) -> list[TrainResult]:
    """:func:`train_dqn` once per seed, with the same keyword arguments."""
    return [train_dqn(config, int(s), **kwargs) for s in seeds]


def ablation_configs(config: DQNConfig) -> dict[str, DQNConfig]:
    """The lecture's ablations: both tricks, no target network, no replay memory.

    "No replay" keeps only the latest ``batch_size`` transitions: every minibatch is the most
    recent, strongly correlated stretch of experience instead of a sample from a long memory.
    "No target network" bootstraps from the online network (still under no_grad).
    """
    return {
        "replay + target network": config,
        "no target network": config.with_(use_target_network=False),
        "no replay": config.with_(buffer_capacity=config.batch_size),
    }
