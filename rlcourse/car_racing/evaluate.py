"""The shipped agent on fixed tracks: its greedy returns (the figure CarRacing's "solved" is about, 900 over 100
tracks) and an episode written as a GIF (``rlcourse play car-racing``)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from rlcourse.car_racing.pixel_dqn import PixelQNetwork
from rlcourse.car_racing.wrappers import pixel_env

EVALUATION_TRACKS = range(100)  # reset(seed=k): the 100 fixed tracks of `rlcourse bench car_racing`


def greedy_action(net: PixelQNetwork, obs: np.ndarray) -> int:
    """argmax_a Q(s, a) of the network in eval mode (no unit dropped)."""
    net.eval()
    with torch.no_grad():
        return int(net(torch.from_numpy(np.asarray(obs)[None])).argmax())


def episode(net: PixelQNetwork, seed: int, frames: list | None = None, env: gym.Env | None = None) -> float:
    """The undiscounted return of one greedy episode on track ``seed`` (gymnasium's reward: +1000/N per tile, −0.1 per
    frame, −100 off the playfield); with ``frames``, each agent step's 96 × 96 RGB view is appended to it. ``env``: a
    :func:`pixel_env` to reuse (the seeded reset makes the episode the same); None: one of its own."""
    own = env is None
    env = pixel_env() if own else env
    obs, _ = env.reset(seed=int(seed))
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(greedy_action(net, obs))
        total += float(reward)
        done = terminated or truncated
        if frames is not None:
            frames.append(env.unwrapped.draw_observation())
    if own:
        env.close()
    return total


def greedy_returns(net: PixelQNetwork, seeds: Iterable[int] = EVALUATION_TRACKS) -> np.ndarray:
    """One greedy episode per track ``reset(seed=k)``, shape (len(seeds),)."""
    torch.set_num_threads(1)
    env = pixel_env()  # one env for all tracks: building one (Box2D world, pygame) per episode is wasted work
    returns = np.array([episode(net, k, env=env) for k in seeds])
    env.close()
    return returns


def write_gif(net: PixelQNetwork, seed: int, path: str | Path, scale: int = 4, fps: int = 12) -> float:
    """One greedy episode on track ``seed`` as an animated GIF (each agent step, i.e. every 4th frame, enlarged
    ``scale`` times); returns the episode's return."""
    from PIL import Image

    frames: list[np.ndarray] = []
    total = episode(net, seed, frames)
    images = [Image.fromarray(np.kron(f, np.ones((scale, scale, 1), dtype=np.uint8))) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return total
