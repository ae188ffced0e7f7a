"""DQN from stacked frames: the DQN report's Q-networks with dropout (Table B.1, §6.3), on rlcourse.dqn's pieces.

The loss, its targets (plain or double DQN) and the target-network updates (hard copy or Polyak average) are
:mod:`rlcourse.dqn.core`'s; this module adds what pixels need: a convolutional Q-network, a replay that stores each
frame once, and a training loop that checkpoints and resumes (image runs take hours) and writes a training log.

The report puts dropout "after the second convolutional layer" and says it "zeroes the weights"; dropout zeroes
activations (units), which is what ``nn.Dropout`` does here. Acting uses the network in eval mode (no units
dropped, the weight-scaling approximation of the report's geometric mean); updates use it in train mode.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from rlcourse.dqn.core import dqn_loss, hard_update, linear_epsilon, polyak_update

# Table B.1: (channels, kernel, stride) per convolution, then the hidden dense layer's width
CONV_LAYERS = {
    "two": (((16, 8, 4), (32, 4, 2)), 256),
    "three": (((32, 8, 4), (64, 4, 2), (64, 3, 1)), 512),
}


class PixelQNetwork(nn.Module):
    """Stacked uint8 frames (B, k, H, W) ↦ (Q(s, a_1), …, Q(s, a_m)), the report's Table B.1 networks.

    Pixels are scaled to [0, 1] inside; ReLU after every layer but the last; dropout with rate ``dropout`` on the
    units after the second convolution (report §6.3: 30 % and 50 %).
    """

    def __init__(
        self, n_actions: int, obs_shape: tuple[int, int, int] = (4, 84, 84), convs: str = "three", dropout: float = 0.0
    ):
        super().__init__()
        layers_spec, dense = CONV_LAYERS[convs]
        layers: list[nn.Module] = []
        channels = obs_shape[0]
        for i, (out, kernel, stride) in enumerate(layers_spec):
            layers += [nn.Conv2d(channels, out, kernel, stride), nn.ReLU()]
            if i == 1:
                layers.append(nn.Dropout(dropout))
            channels = out
        self.features = nn.Sequential(*layers, nn.Flatten())
        with torch.no_grad():
            n_flat = self.features(torch.zeros(1, *obs_shape)).shape[1]
        self.head = nn.Sequential(nn.Linear(n_flat, dense), nn.ReLU(), nn.Linear(dense, n_actions))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(obs.float() / 255.0))


# --------------------------------------------------------------------------------------------
# Replay: each frame stored once
# --------------------------------------------------------------------------------------------
TRANSITION = np.dtype(
    [("next_end", np.int64), ("action", np.int64), ("reward", np.float32), ("terminated", np.float32)]
)


class FrameReplay:
    """Replay memory of transitions (s, a, r, s', terminated) between stacks of k frames, each frame stored once.

    An observation s_t = (x_{t−k+1}, …, x_t) shares k − 1 frames with s_{t+1}, so the buffer keeps a ring of
    ``capacity`` uint8 frames and, per transition, where its s' ends; a sample gathers the k + 1 frames
    x_{t−k+1} … x_{t+1} and splits them into s and s' (k = 4 at 84 × 84: 7 KB per transition instead of 56 KB).
    A push whose s is not the last s' (a new episode) first writes s's own k frames. A transition is sampled
    (uniformly, with replacement, from the buffer's seeded Generator) while all its frames are held; ``len`` is
    their number, at most ``capacity − k``. ``push`` raises if s' is not s shifted by one frame.
    """

    def __init__(self, capacity: int, frame_shape: tuple[int, ...], stack: int, seed: int | None = None):
        if capacity <= stack:
            raise ValueError(f"a transition needs stack + 1 = {stack + 1} frames; capacity {capacity} holds fewer")
        self.capacity, self.stack = int(capacity), int(stack)
        self.frames = np.zeros((self.capacity, *frame_shape), dtype=np.uint8)
        # one record per transition; next_end is the absolute index of s' newest frame
        self.records = np.zeros(self.capacity, dtype=TRANSITION)
        self.rng = np.random.default_rng(seed)
        self.n_frames = 0  # frames written so far; frame j lives at j mod capacity
        self.n_pushed = 0  # transitions pushed so far; transition i lives at i mod capacity
        self.oldest = 0  # the oldest transition whose frames are all held

    def _append(self, frame: np.ndarray) -> None:
        self.frames[self.n_frames % self.capacity] = frame
        self.n_frames += 1

    def _stack(self, end: np.ndarray | int, length: int) -> np.ndarray:
        """Frames end − length + 1 … end (absolute indices), along a new axis after the batch's."""
        return self.frames[(np.asarray(end)[..., None] + np.arange(1 - length, 1)) % self.capacity]

    def push(self, obs: np.ndarray, action: int, reward: float, next_obs: np.ndarray, terminated: bool) -> None:
        if not np.array_equal(next_obs[:-1], obs[1:]):
            raise ValueError(
                "FrameReplay stores stacks of frames: next_obs[:-1] must equal obs[1:] (the stack "
                "shifted by one frame, as gymnasium's FrameStackObservation gives)"
            )
        k = self.stack
        if self.n_pushed == 0 or not np.array_equal(obs, self._stack(self.n_frames - 1, k)):
            for frame in obs:  # a new episode: its first observation's frames
                self._append(frame)
        self._append(next_obs[-1])
        i = self.n_pushed % self.capacity
        self.records[i] = (self.n_frames - 1, action, reward, terminated)
        self.n_pushed += 1
        first_held = self.n_frames - self.capacity
        while (
            self.records["next_end"][self.oldest % self.capacity] - k < first_held
        ):  # its s starts on an overwritten frame
            self.oldest += 1

    def sample(self, batch_size: int) -> dict[str, np.ndarray]:
        idx = (self.oldest + self.rng.integers(0, len(self), size=batch_size)) % self.capacity
        records = self.records[idx]
        frames = self._stack(records["next_end"], self.stack + 1)
        return {
            "obs": frames[:, :-1],
            "action": records["action"],
            "reward": records["reward"],
            "next_obs": frames[:, 1:],
            "terminated": records["terminated"],
        }

    def __len__(self) -> int:
        return self.n_pushed - self.oldest

    def state_dict(self) -> dict:
        """Everything held (frames written, transitions pushed, the sampling Generator), as tensors and ints."""
        n_f, n_t = min(self.n_frames, self.capacity), min(self.n_pushed, self.capacity)
        arrays = {"frames": self.frames[:n_f], **{k: self.records[k][:n_t] for k in TRANSITION.names}}
        return {
            **{k: torch.from_numpy(v.copy()) for k, v in arrays.items()},
            "n_frames": self.n_frames,
            "n_pushed": self.n_pushed,
            "oldest": self.oldest,
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict) -> None:
        self.frames[: len(state["frames"])] = state["frames"].numpy()
        for key in TRANSITION.names:
            self.records[key][: len(state[key])] = state[key].numpy()
        self.n_frames, self.n_pushed, self.oldest = state["n_frames"], state["n_pushed"], state["oldest"]
        self.rng.bit_generator.state = state["rng"]


# --------------------------------------------------------------------------------------------
# Configuration and training
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PixelDQNConfig:
    """Hyperparameters; the defaults are the report's Table B.3 where it gives them.

    Table B.3: three convolutions, ε 1 → 0.1 linearly over 250 000 frames, lr 0.00025, γ 0.99, batch 32, memory
    100 000. The report does not state the optimiser, the update period, the target period or the loss; Adam,
    an update every 4 steps and Huber follow Mnih et al. (2015); the target network is Polyak-averaged with
    τ = 0.005 per update (``tau = 1``: hard copies every ``target_update_every`` steps instead).
    """

    total_steps: int = 250_000  # agent steps (with the wrappers' frame skip, env frames are 4× as many)
    convs: str = "three"  # Table B.1: "two" or "three"
    dropout: float = 0.0  # report §6.3: 0.3, 0.5
    lr: float = 2.5e-4
    gamma: float = 0.99
    batch_size: int = 32
    buffer_capacity: int = 100_000  # frames held by the replay
    learning_starts: int = 5_000
    train_every: int = 4
    double: bool = False
    tau: float = 0.005  # < 1: θ_old ← (1 − τ) θ_old + τ w after every update; 1: hard copies
    target_update_every: int = 10_000  # env steps between hard copies (tau == 1 only)
    huber: bool = True
    eps_start: float = 1.0
    eps_end: float = 0.1
    eps_duration: int = 250_000
    log_every: int = 1_000  # steps per averaged loss

    def with_(self, **changes) -> PixelDQNConfig:
        return replace(self, **changes)


@dataclass
class PixelDQNResult:
    config: PixelDQNConfig
    seed: int
    episode_returns: np.ndarray
    episode_end_steps: np.ndarray
    loss_steps: np.ndarray
    losses: np.ndarray
    steps: int  # agent steps taken
    cpu_seconds: float  # process CPU time, over all the sessions of a resumed run
    q_net: PixelQNetwork | None = field(default=None, repr=False)


def episode_seed(seed: int, episode: int) -> int:
    """The reset seed of episode ``episode`` of run ``seed``: a resumed run restarts its env from it."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


def _save(path: Path, state: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)  # a run killed while saving keeps its previous checkpoint


def train_pixel_dqn(
    config: PixelDQNConfig,
    seed: int,
    make_env: Callable[[], gym.Env],
    *,
    checkpoint: str | Path | None = None,
    checkpoint_every: int = 10_000,
    resume: bool = False,
    pause_at: int | None = None,
    progress: bool = True,
) -> PixelDQNResult:
    """DQN on any env of (k, H, W) uint8 stacked frames and discrete actions, resumable bit for bit.

    Per step: a ~ ε-greedy(Q(s, ·|w)) (network in eval mode), store the transition (a truncation is not terminal),
    and every ``train_every`` steps one update on :func:`rlcourse.dqn.core.dqn_loss` (``double``: double-DQN
    targets), followed by the target update. Episode e resets with :func:`episode_seed` (seed, e).

    ``checkpoint``: written at the first episode end after every ``checkpoint_every`` steps (an env's physics cannot
    be saved, so a run stops and restarts between episodes) with the networks, Adam's state, the whole replay, the
    RNG states (numpy, torch), the counters and the logs. ``resume``: continue from it (or start if it does not
    exist); the result is the one of a run never stopped. ``pause_at``: stop at the first checkpoint from that step
    on (to split a run into sessions). Bit for bit with ``torch.set_num_threads(1)``.
    """
    cfg, path = config, Path(checkpoint) if checkpoint is not None else None
    if pause_at is not None and path is None:
        raise ValueError("pause_at needs a checkpoint path to resume from")
    seeds = np.random.SeedSequence(seed).generate_state(3)
    env = make_env()
    obs_shape, n_actions = env.observation_space.shape, int(env.action_space.n)
    with torch.random.fork_rng(devices=[]):  # weights and dropout masks from the run's seed; the caller's RNG kept
        torch.manual_seed(int(seeds[0]))
        q_net = PixelQNetwork(n_actions, obs_shape, cfg.convs, cfg.dropout)
        target_net = PixelQNetwork(n_actions, obs_shape, cfg.convs, cfg.dropout)
        target_net.load_state_dict(q_net.state_dict())
        target_net.requires_grad_(False).eval()  # its targets never drop units
        optimizer = torch.optim.Adam(q_net.parameters(), lr=cfg.lr)
        buffer = FrameReplay(cfg.buffer_capacity, obs_shape[1:], obs_shape[0], int(seeds[1]))
        rng = np.random.default_rng(seeds[2])  # ε-greedy
        log = {k: [] for k in ("ret", "ret_step", "loss", "loss_step")}
        step, episode, cpu_before = 0, 0, 0.0
        loss_sum, loss_count = 0.0, 0  # losses since the last logged average
        if resume and path is not None and path.exists():
            state = torch.load(path, weights_only=True)
            if state["config"] != asdict(cfg) or state["seed"] != seed:
                raise ValueError(f"{path} is a checkpoint of another run (config or seed differ)")
            q_net.load_state_dict(state["q_net"])
            target_net.load_state_dict(state["target_net"])
            optimizer.load_state_dict(state["optimizer"])
            buffer.load_state_dict(state["buffer"])
            rng.bit_generator.state = state["rng"]
            torch.set_rng_state(state["torch_rng"])
            step, episode, cpu_before, log = state["step"], state["episode"], state["cpu_seconds"], state["log"]
            loss_sum, loss_count = state["loss_window"]

        start = time.process_time()
        next_checkpoint = (step // checkpoint_every + 1) * checkpoint_every
        obs, episode_return = None, 0.0
        bar = tqdm(
            initial=step, total=cfg.total_steps, disable=not progress, desc=f"pixel DQN seed {seed}", leave=False
        )
        while step < cfg.total_steps:
            if obs is None:
                obs, _ = env.reset(seed=episode_seed(seed, episode))
            step += 1
            eps = linear_epsilon(step - 1, cfg.eps_start, cfg.eps_end, cfg.eps_duration)
            if rng.random() < eps:
                action = int(rng.integers(n_actions))
            else:
                q_net.eval()
                with torch.no_grad():
                    action = int(q_net(torch.from_numpy(obs[None])).argmax())
            next_obs, reward, terminated, truncated, _ = env.step(action)
            buffer.push(obs, action, float(reward), next_obs, bool(terminated))
            episode_return += float(reward)
            obs = next_obs

            if step >= cfg.learning_starts and step % cfg.train_every == 0:
                q_net.train()
                batch = {k: torch.from_numpy(v) for k, v in buffer.sample(cfg.batch_size).items()}
                loss = dqn_loss(q_net, target_net, batch, cfg.gamma, double=cfg.double, huber=cfg.huber)
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                loss_sum, loss_count = loss_sum + float(loss.detach()), loss_count + 1
                if cfg.tau < 1.0:
                    polyak_update(target_net, q_net, cfg.tau)
            if cfg.tau >= 1.0 and step % cfg.target_update_every == 0:
                hard_update(target_net, q_net)
            if step % cfg.log_every == 0 and loss_count:
                log["loss"].append(loss_sum / loss_count)
                log["loss_step"].append(step)
                loss_sum, loss_count = 0.0, 0
            bar.update()

            if terminated or truncated:
                log["ret"].append(episode_return)
                log["ret_step"].append(step)
                episode, obs, episode_return = episode + 1, None, 0.0
                if path is not None and step >= next_checkpoint:
                    next_checkpoint = (step // checkpoint_every + 1) * checkpoint_every
                    _save(
                        path,
                        {
                            "config": asdict(cfg),
                            "seed": seed,
                            "step": step,
                            "episode": episode,
                            "log": log,
                            "cpu_seconds": cpu_before + time.process_time() - start,
                            "loss_window": (loss_sum, loss_count),
                            "q_net": q_net.state_dict(),
                            "target_net": target_net.state_dict(),
                            "optimizer": optimizer.state_dict(),
                            "buffer": buffer.state_dict(),
                            "rng": rng.bit_generator.state,
                            "torch_rng": torch.get_rng_state(),
                        },
                    )
                    if pause_at is not None and step >= pause_at:
                        break
        bar.close()
    env.close()
    arr = {k: np.asarray(v) for k, v in log.items()}
    return PixelDQNResult(
        cfg,
        seed,
        arr["ret"],
        arr["ret_step"],
        arr["loss_step"],
        arr["loss"],
        step,
        cpu_before + time.process_time() - start,
        q_net,
    )


# --------------------------------------------------------------------------------------------
# Training log
# --------------------------------------------------------------------------------------------
def training_log(
    result: PixelDQNResult, command: str, env_description: str, frame_skip: int = 1, n_blocks: int = 10
) -> str:
    """A Markdown record of a run, as data/td_gammon_40.md: the command, seeds, frames, CPU time, the configuration
    and the learning curve (mean training return, with exploration, of the episodes ending in each of ``n_blocks``
    equal stretches of steps, and the mean loss there)."""
    cfg = result.config
    lines = [
        f"# Pixel DQN run, seed {result.seed}",
        "",
        "| | |",
        "|---|---|",
        f"| command (reproduces it bit for bit, `torch.set_num_threads(1)`) | `{command}` |",
        f"| environment | {env_description} |",
        f"| seed | {result.seed} (weights, dropout masks, replay sampling, ε-greedy; episode e resets with "
        f"`episode_seed({result.seed}, e)`) |",
        f"| agent steps | {result.steps:,} ({result.steps * frame_skip:,} env frames at frame skip {frame_skip}) |",
        f"| episodes | {len(result.episode_returns):,} |",
        f"| CPU time | {result.cpu_seconds:,.0f} s (process time, all sessions of the run) |",
        f"| configuration | {', '.join(f'{k}={v}' for k, v in asdict(cfg).items())} |",
        "",
        "## Learning curve",
        "",
        "| steps | episodes ended | mean training return | mean loss |",
        "|---:|---:|---:|---:|",
    ]
    edges = np.linspace(0, result.steps, n_blocks + 1)
    for lo, hi in zip(edges[:-1], edges[1:]):
        ended = (result.episode_end_steps > lo) & (result.episode_end_steps <= hi)
        in_block = (result.loss_steps > lo) & (result.loss_steps <= hi)
        ret = f"{result.episode_returns[ended].mean():.1f}" if ended.any() else "–"
        loss = f"{result.losses[in_block].mean():.4g}" if in_block.any() else "–"
        lines.append(f"| {int(lo):,}–{int(hi):,} | {int(ended.sum())} | {ret} | {loss} |")
    return "\n".join(lines) + "\n"


def write_training_log(
    path: str | Path, result: PixelDQNResult, command: str, env_description: str, frame_skip: int = 1
) -> None:
    """Write :func:`training_log` to ``path``."""
    Path(path).write_text(training_log(result, command, env_description, frame_skip), encoding="utf-8")
