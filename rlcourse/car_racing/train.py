"""The shipped CarRacing agent: the DQN report's pixel DQN trained by ``rlcourse train car-racing``, in sessions.

Training takes CPU-hours, so it runs in stages that survive the end of a session: each stage resumes the
checkpoint (networks, Adam, the whole replay, every random state; see
:func:`rlcourse.car_racing.pixel_dqn.train_pixel_dqn`) and stops at the first episode end after its step budget,
and a resumed run is the run never stopped, bit for bit. After every stage the current greedy network and the
training log are written to ``data/car_racing/``: what is shipped is always the output of this command.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import torch

from rlcourse.car_racing.pixel_dqn import (
    PixelDQNConfig,
    PixelDQNResult,
    PixelQNetwork,
    train_pixel_dqn,
    write_training_log,
)
from rlcourse.car_racing.wrappers import pixel_env

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "car_racing"
CHECKPOINTS = ROOT / "build" / "car_racing"
FRAME_SKIP = 4
#: The report's §6.3 agent (dropout 50 % after the second convolution, Table B.3's ε schedule, learning rate, γ,
#: batch and memory), with its two-convolution network of Table B.1 (a third of the three-convolution net's CPU time
#: per update), trained on random tracks for 1 M agent steps (4 M frames).
SHIPPED = PixelDQNConfig(total_steps=1_000_000, convs="two", dropout=0.5)
ENV = (
    "rlcourse/CarRacingFast-v0 (gymnasium's CarRacing-v3 physics and track, our renderer), the report's 5 actions, "
    f"frame skip {FRAME_SKIP}, grayscale, 84 × 84 crop, 4 frames stacked; random tracks"
)


def weights_path(seed: int) -> Path:
    return DATA / f"dqn_seed{seed}.pt"


def train_stage(seed: int, steps: int, config: PixelDQNConfig = SHIPPED, progress: bool = True) -> PixelDQNResult:
    """Resume (or start) run ``seed`` and train until the first checkpoint at or after ``steps`` more agent steps,
    then write the greedy network and the log to ``data/car_racing/``."""
    if steps < 1:
        raise ValueError(f"steps must be at least 1 (got {steps})")
    torch.set_num_threads(1)  # bit-for-bit reproducible (and one core, as every course run)
    CHECKPOINTS.mkdir(parents=True, exist_ok=True)
    DATA.mkdir(parents=True, exist_ok=True)
    checkpoint = CHECKPOINTS / f"dqn_seed{seed}.pt"
    done = torch.load(checkpoint, weights_only=True)["step"] if checkpoint.exists() else 0
    result = train_pixel_dqn(
        config,
        seed,
        pixel_env,
        checkpoint=checkpoint,
        checkpoint_every=min(50_000, steps),
        resume=True,
        pause_at=done + steps,
        progress=progress,
    )
    torch.save({"config": asdict(config), "seed": seed, "steps": result.steps, "q_net": result.q_net.state_dict()},
               weights_path(seed))  # fmt: skip
    command = f"rlcourse train car-racing --seed {seed} --steps {steps}  # repeated: each run is one stage"
    write_training_log(DATA / f"training_seed{seed}.md", result, command, ENV, FRAME_SKIP)
    return result


def load_agent(seed: int = 0) -> PixelQNetwork:
    """The shipped greedy Q-network (eval mode: no unit dropped)."""
    path = weights_path(seed)
    if not path.is_file():
        raise FileNotFoundError(f"no trained agent at {path}: train one with `rlcourse train car-racing --seed {seed}`")
    state = torch.load(path, weights_only=True)
    env = pixel_env()
    net = PixelQNetwork(int(env.action_space.n), env.observation_space.shape, state["config"]["convs"],
                        state["config"]["dropout"])  # fmt: skip
    env.close()
    net.load_state_dict(state["q_net"])
    return net.eval()
