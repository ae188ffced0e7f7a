"""Deep deterministic policy gradient, DDPG (Lillicrap et al. 2016), the continuous-actions thesis' actor-critic.

An actor μ(s | θ^μ) maps a state to an action, a critic Q(s, a | θ^Q) values the pair. Per minibatch replayed from
a buffer of transitions (s, a, r, s', d):

    critic:  minimise ½ mean (Q(s, a | θ^Q) − y)²   with   y = r + γ (1 − d) Q'(s', μ'(s' | θ^μ') | θ^Q')
    actor:   minimise − mean Q(s, μ(s | θ^μ) | θ^Q)   (the deterministic policy gradient, through the critic)
    targets: θ' ← (1 − τ) θ' + τ θ   for both target networks (:func:`rlcourse.dqn.core.polyak_update`)

Exploration adds noise to μ(s): Gaussian (as rl-zoo's Pendulum DDPG) or Ornstein-Uhlenbeck (the paper's and the
thesis'). The thesis writes its soft update θ' ← τ θ' + (1 − τ) θ (its τ = 0.8 keeps 80 % of the target); here τ
is the paper's, the weight of the online network.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from rlcourse.bench import Figure
from rlcourse.dqn.core import QNetwork, ReplayBuffer, polyak_update


@dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters; the defaults are the Pendulum-v1 configuration of the benchmark.

    rl-zoo's Pendulum DDPG (hyperparams/ddpg.yml: γ 0.98, lr 1e-3, Gaussian noise σ = 0.1, buffer 200 000; τ 0.005
    and batch 256, which the file does not set) with three changes: 64-64 networks instead of 400-300 (a few times
    less compute), updates from step 1 000 instead of 10 000, and one update after every step instead of an
    episode's worth after every episode (the same number of updates).
    """

    env_id: str = "Pendulum-v1"
    total_steps: int = 20_000
    hidden: tuple[int, ...] = (64, 64)
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    gamma: float = 0.98
    tau: float = 0.005
    batch_size: int = 256
    buffer_capacity: int = 200_000
    learning_starts: int = 1_000  # uniformly random actions before; updates from then on
    noise: str = "gaussian"  # "gaussian" or "ou" (Ornstein-Uhlenbeck)
    noise_sigma: float = 0.1  # in units of the action range's half-width
    ou_theta: float = 0.15  # OU's pull back to 0 per step (Lillicrap et al.: 0.15 with σ 0.2)
    eval_every: int = 2_000
    eval_episodes: int = 10

    def with_(self, **changes) -> DDPGConfig:
        return replace(self, **changes)


# --------------------------------------------------------------------------------------------
# Networks and replay
# --------------------------------------------------------------------------------------------
class Actor(nn.Module):
    """μ(s) = c + h · tanh(f(s)): an MLP f squashed into the box [c − h, c + h] of the action space."""

    def __init__(self, obs_dim: int, low: np.ndarray, high: np.ndarray, hidden: tuple[int, ...]):
        super().__init__()
        self.body = QNetwork(obs_dim, len(low), hidden)  # the course's MLP, one output per action dimension
        self.register_buffer("center", torch.as_tensor((high + low) / 2, dtype=torch.float32))
        self.register_buffer("half_width", torch.as_tensor((high - low) / 2, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.center + self.half_width * torch.tanh(self.body(obs))


class Critic(nn.Module):
    """Q(s, a) = f([s, a]): an MLP on the state and the action side by side, one output."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...]):
        super().__init__()
        self.body = QNetwork(obs_dim + action_dim, 1, hidden)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.body(torch.cat([obs, action], dim=-1)).squeeze(-1)


class ContinuousReplayBuffer(ReplayBuffer):
    """:class:`rlcourse.dqn.core.ReplayBuffer` holding an action vector (float32) per transition instead of an index."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int, seed: int | None = None):
        super().__init__(capacity, obs_dim, seed)
        self.action = np.zeros((self.capacity, action_dim), dtype=np.float32)


# --------------------------------------------------------------------------------------------
# Exploration noise
# --------------------------------------------------------------------------------------------
class GaussianNoise:
    """N_t ~ N(0, σ² I), independent from step to step."""

    def __init__(self, sigma: np.ndarray, rng: np.random.Generator):
        self.sigma, self.rng = np.asarray(sigma, dtype=np.float64), rng

    def reset(self) -> None:
        """Nothing to forget: the noise has no state."""

    def __call__(self) -> np.ndarray:
        return self.sigma * self.rng.standard_normal(self.sigma.shape)


class OrnsteinUhlenbeckNoise:
    """N_t = N_{t−1} − θ N_{t−1} + σ ε_t, ε_t ~ N(0, I), N_0 = 0 (Euler step dt = 1 of dX = −θ X dt + σ dW).

    Temporally correlated: the thesis' reason is a car with inertia, where independent noise averages out.
    """

    def __init__(self, sigma: np.ndarray, theta: float, rng: np.random.Generator):
        self.sigma, self.theta, self.rng = np.asarray(sigma, dtype=np.float64), theta, rng
        self.state = np.zeros_like(self.sigma)

    def reset(self) -> None:
        """Start a new episode at N_0 = 0."""
        self.state = np.zeros_like(self.sigma)

    def __call__(self) -> np.ndarray:
        self.state = self.state - self.theta * self.state + self.sigma * self.rng.standard_normal(self.sigma.shape)
        return self.state


# --------------------------------------------------------------------------------------------
# The three losses' pieces (ex7 answers)
# --------------------------------------------------------------------------------------------
def critic_target(
    target_actor: Callable[[torch.Tensor], torch.Tensor],
    target_critic: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    reward: torch.Tensor,
    next_obs: torch.Tensor,
    terminated: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """y = r + γ (1 − d) Q'(s', μ'(s'))  with the target networks μ', Q', and no gradient (a fixed regression target).

    d = 1 only when s' is terminal; a time-limit truncation still bootstraps.
    """
    with torch.no_grad():
        return reward + gamma * (1.0 - terminated) * target_critic(next_obs, target_actor(next_obs))


def critic_loss(critic: Callable[[torch.Tensor, torch.Tensor], torch.Tensor], batch: dict, y: torch.Tensor):
    """L(θ^Q) = ½ mean_j (Q(s_j, a_j | θ^Q) − y_j)²."""
    return 0.5 * nn.functional.mse_loss(critic(batch["obs"], batch["action"]), y)


def actor_loss(
    actor: Callable[[torch.Tensor], torch.Tensor],
    critic: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    obs: torch.Tensor,
) -> torch.Tensor:
    """L(θ^μ) = − mean_j Q(s_j, μ(s_j | θ^μ)): its gradient is the deterministic policy gradient
    − mean_j ∇_a Q(s_j, a)|_{a = μ(s_j)} ∇_θ^μ μ(s_j) (Silver et al. 2014), so descent moves μ uphill on Q."""
    return -critic(obs, actor(obs)).mean()


# --------------------------------------------------------------------------------------------
# One update and the loop
# --------------------------------------------------------------------------------------------
@dataclass
class DDPGAgent:
    actor: Actor
    critic: Critic
    target_actor: Actor
    target_critic: Critic
    actor_optimizer: torch.optim.Optimizer
    critic_optimizer: torch.optim.Optimizer


def make_agent(obs_dim: int, low: np.ndarray, high: np.ndarray, config: DDPGConfig, seed: int) -> DDPGAgent:
    """Actor, critic, their target copies and Adam optimisers; weights from ``seed`` (torch's global RNG untouched)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        actor = Actor(obs_dim, low, high, config.hidden)
        critic = Critic(obs_dim, len(low), config.hidden)
    target_actor, target_critic = copy.deepcopy(actor), copy.deepcopy(critic)
    target_actor.requires_grad_(False)
    target_critic.requires_grad_(False)
    return DDPGAgent(
        actor,
        critic,
        target_actor,
        target_critic,
        torch.optim.Adam(actor.parameters(), lr=config.actor_lr, fused=True),
        torch.optim.Adam(critic.parameters(), lr=config.critic_lr, fused=True),
    )


def ddpg_update(agent: DDPGAgent, batch: dict[str, torch.Tensor], gamma: float, tau: float) -> tuple[float, float]:
    """One DDPG step on a minibatch: critic descent on L(θ^Q), then actor descent on L(θ^μ) through the updated
    critic, then both soft target updates (Lillicrap et al., Algorithm 1). Returns the two losses."""
    y = critic_target(
        agent.target_actor, agent.target_critic, batch["reward"], batch["next_obs"], batch["terminated"], gamma
    )
    q_loss = critic_loss(agent.critic, batch, y)
    agent.critic_optimizer.zero_grad(set_to_none=True)
    q_loss.backward()
    agent.critic_optimizer.step()

    # the actor's loss differentiates through the critic; only the actor's optimiser steps, and the critic's
    # gradients it leaves behind are cleared by the next critic update
    mu_loss = actor_loss(agent.actor, agent.critic, batch["obs"])
    agent.actor_optimizer.zero_grad(set_to_none=True)
    mu_loss.backward()
    agent.actor_optimizer.step()

    polyak_update(agent.target_critic, agent.critic, tau)
    polyak_update(agent.target_actor, agent.actor, tau)
    return float(q_loss.detach()), float(mu_loss.detach())


def network_weights(net: nn.Module) -> list[np.ndarray]:
    """The parameters of ``net`` as float32 numpy arrays (copies), in ``net.parameters()`` order."""
    return [p.detach().numpy().copy() for p in net.parameters()]


def _set_weights(net: nn.Module, weights: list) -> None:
    with torch.no_grad():
        for p, w in zip(net.parameters(), weights, strict=True):
            p.copy_(torch.as_tensor(np.asarray(w, dtype=np.float32)))


def ddpg_update_with(step: Callable[..., dict]) -> Callable[[DDPGAgent, dict, float, float], tuple[float, float]]:
    """A DDPG update for :func:`train_ddpg` ``(update=...)`` whose three pieces come from one call of ``step``.

    ``step(weights, batch, gamma, tau)`` gets the four networks' weights (dict ``actor``, ``critic``,
    ``target_actor``, ``target_critic`` of :func:`network_weights`) and the minibatch as numpy arrays, and
    returns, as :func:`rlcourse.grading.probes.ddpg_pieces_step` does:

        target_actor, target_critic: the target networks after the soft update θ' ← (1 − τ) θ' + τ θ with the
            online networks as they are now (the previous update's soft update, done one call late: the targets
            are not used in between, and at the first update the copies do not move);
        y: the critic's targets r + γ (1 − d) Q'(s', μ'(s')) with those target networks;
        actor_value, actor_grads: the actor's loss − mean Q(s, μ(s)) and its gradient for each actor parameter,
            with the critic as it is before this update's critic step.

    The critic then descends ½ mean (Q(s, a) − y)² and the actor its gradient, here (both losses from the networks
    before the update: the actor's gradient uses the critic before its step, where :func:`ddpg_update` uses the
    critic after it). So one call per update is all a grader needs to run the student's pieces in their process.
    """

    def update(agent: DDPGAgent, batch: dict[str, torch.Tensor], gamma: float, tau: float) -> tuple[float, float]:
        weights = {
            name: network_weights(getattr(agent, name)) for name in ("actor", "critic", "target_actor", "target_critic")
        }
        got = step(weights, {k: v.numpy() for k, v in batch.items()}, gamma, tau)
        _set_weights(agent.target_actor, got["target_actor"])
        _set_weights(agent.target_critic, got["target_critic"])
        q_loss = critic_loss(agent.critic, batch, torch.as_tensor(np.asarray(got["y"], dtype=np.float32)))
        agent.critic_optimizer.zero_grad(set_to_none=True)
        q_loss.backward()
        agent.critic_optimizer.step()
        agent.actor_optimizer.zero_grad(set_to_none=True)
        for p, g in zip(agent.actor.parameters(), got["actor_grads"], strict=True):
            p.grad = torch.as_tensor(np.asarray(g, dtype=np.float32)).reshape(p.shape).clone()
        agent.actor_optimizer.step()
        return float(q_loss.detach()), float(got["actor_value"])

    return update


def make_noise(config: DDPGConfig, half_width: np.ndarray, rng: np.random.Generator):
    sigma = config.noise_sigma * half_width
    if config.noise == "gaussian":
        return GaussianNoise(sigma, rng)
    if config.noise == "ou":
        return OrnsteinUhlenbeckNoise(sigma, config.ou_theta, rng)
    raise ValueError(f"noise is 'gaussian' or 'ou'; got {config.noise!r}")


def evaluate_policy(policy: Callable[[np.ndarray], np.ndarray], env_id: str, n_episodes: int, seed: int) -> np.ndarray:
    """Returns of ``n_episodes`` episodes of a = policy(s) (a batch (n, obs_dim) → (n, action_dim)), side by side;
    each counts until its first termination or truncation."""
    envs = gym.make_vec(env_id, num_envs=n_episodes, vectorization_mode="sync")
    obs, _ = envs.reset(seed=seed)
    returns, alive = np.zeros(n_episodes), np.ones(n_episodes, dtype=bool)
    while alive.any():
        obs, reward, terminated, truncated, _ = envs.step(policy(np.asarray(obs, dtype=np.float32)))
        returns += reward * alive
        alive &= ~(terminated | truncated)
    envs.close()
    return returns


def deterministic_policy(actor: Actor) -> Callable[[np.ndarray], np.ndarray]:
    """a = μ(s) in numpy, no noise: the policy DDPG learns, as it is evaluated."""

    def policy(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return actor(torch.as_tensor(obs)).numpy()

    return policy


@dataclass
class DDPGResult:
    config: DDPGConfig
    seed: int
    episode_returns: np.ndarray  # return of each finished training episode (with exploration noise)
    episode_end_steps: np.ndarray
    eval_steps: np.ndarray  # env step of each evaluation of μ
    eval_returns: np.ndarray  # mean return of μ over config.eval_episodes episodes
    cpu_seconds: float  # process CPU time of the whole run, evaluations included
    agent: DDPGAgent | None = field(default=None, repr=False)


def train_ddpg(
    config: DDPGConfig = DDPGConfig(),
    seed: int = 0,
    *,
    progress: bool = True,
    update: Callable[[DDPGAgent, dict, float, float], object] | None = None,
    solved_threshold: float | None = None,
) -> DDPGResult:
    """DDPG on a gymnasium env with a Box action space; bit-for-bit the same run for the same seed (with
    ``torch.set_num_threads(1)``: other thread counts may sum in another order).

    Per env step: a = clip(μ(s) + N_t) (uniform random for the first ``learning_starts`` steps), store
    (s, a, r, s', terminated), then one :func:`ddpg_update` on a replayed minibatch (or ``update(agent, batch,
    gamma, tau)``: e.g. :func:`ddpg_update_with` pieces). μ is evaluated without noise every ``eval_every`` steps
    and at the end, on separate envs (the training stream is not disturbed); with ``solved_threshold`` training
    stops at the first evaluation whose mean return reaches it.
    """
    update = update or ddpg_update
    cfg = config
    seeds = np.random.SeedSequence(seed).generate_state(4)
    env = gym.make(cfg.env_id)
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    obs_dim = env.observation_space.shape[0]
    agent = make_agent(obs_dim, low, high, cfg, int(seeds[0]))
    buffer = ContinuousReplayBuffer(cfg.buffer_capacity, obs_dim, len(low), int(seeds[1]))
    rng = np.random.default_rng(seeds[2])  # warm-up actions and exploration noise
    noise = make_noise(cfg, (high - low) / 2, rng)
    act = deterministic_policy(agent.actor)

    log = {k: [] for k in ("ret", "ret_step", "ev", "ev_step")}
    obs, _ = env.reset(seed=int(seeds[3]))
    episode_return = 0.0
    start = time.process_time()
    bar = tqdm(total=cfg.total_steps, disable=not progress, desc=f"DDPG seed {seed}", leave=False)
    for step in range(1, cfg.total_steps + 1):
        if step <= cfg.learning_starts:
            action = rng.uniform(low, high)
        else:
            action = np.clip(act(obs) + noise(), low, high)
        next_obs, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
        buffer.push(obs, action, float(reward), next_obs, bool(terminated))
        episode_return += float(reward)
        obs = next_obs
        if terminated or truncated:
            log["ret"].append(episode_return)
            log["ret_step"].append(step)
            episode_return = 0.0
            noise.reset()
            obs, _ = env.reset()

        if step >= cfg.learning_starts:
            batch = {k: torch.from_numpy(v) for k, v in buffer.sample(cfg.batch_size).items()}  # all float32
            update(agent, batch, cfg.gamma, cfg.tau)
        if step % cfg.eval_every == 0 or step == cfg.total_steps:
            log["ev"].append(float(evaluate_policy(act, cfg.env_id, cfg.eval_episodes, seed=10_000 + step).mean()))
            log["ev_step"].append(step)
            bar.set_postfix(mu=f"{log['ev'][-1]:.0f}")
            if solved_threshold is not None and log["ev"][-1] >= solved_threshold:
                break
        bar.update()
    bar.close()
    env.close()
    arr = {k: np.asarray(v) for k, v in log.items()}
    return DDPGResult(
        cfg, seed, arr["ret"], arr["ret_step"], arr["ev_step"], arr["ev"], time.process_time() - start, agent
    )


# --------------------------------------------------------------------------------------------
# Benchmark
# --------------------------------------------------------------------------------------------
PENDULUM_SOLVED = -200.0  # mean return of μ that counts as swinging up and holding


def ddpg_pendulum_figures(quick: bool = False) -> list[Figure]:
    """Pendulum-v1, 5 seeds × 20 000 steps (quick: 2 seeds × 3 000): the return of μ at the last step per seed,
    how many seeds reach −200, and CPU time; beside rl-zoo's DDPG at 20 000 steps."""
    torch.set_num_threads(1)
    config = DDPGConfig(total_steps=3_000, eval_every=1_000) if quick else DDPGConfig()
    seeds = range(2) if quick else range(5)
    results = [train_ddpg(config, seed, progress=False) for seed in seeds]
    steps = f"{config.total_steps:,} steps"
    figures = [
        Figure(
            f"Pendulum-v1 DDPG seed {r.seed}: return of μ at {steps} ({config.eval_episodes} episodes)",
            r.eval_returns[-1],
            goal=f">= {PENDULUM_SOLVED:.0f}",
            reference="rl-zoo DDPG: -152.1 ± 94.3 at 20 k",
            ok=bool(r.eval_returns[-1] >= PENDULUM_SOLVED),
        )
        for r in results
    ]
    solved = sum(r.eval_returns[-1] >= PENDULUM_SOLVED for r in results)
    need = 4 if not quick else 0
    figures += [
        Figure(
            f"Pendulum-v1 DDPG: seeds with return >= -200 at {steps}",
            solved,
            f"of {len(results)}",
            goal=f">= {need}" if need else "",
            reference="issue #16: 4 of 5",
            ok=bool(solved >= need) if need else None,
        ),
        Figure(
            f"Pendulum-v1 DDPG: mean return of μ at {steps} over seeds",
            float(np.mean([r.eval_returns[-1] for r in results])),
            reference="rl-zoo DDPG: -152.1 ± 94.3 at 20 k",
        ),
        Figure(
            f"Pendulum-v1 DDPG: CPU time per run of {steps} (mean of seeds, evaluations included)",
            float(np.mean([r.cpu_seconds for r in results])),
            "s",
            reference="a 64-64 DDPG measured here: -110 in 12 k steps, 20 CPU-s",
        ),
    ]
    return figures
