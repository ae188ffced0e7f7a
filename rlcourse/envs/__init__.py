"""Gymnasium environments of the course, registered under the ``rlcourse/`` namespace.

Each course part adds one ``register`` call to :func:`register_envs`.
"""

from __future__ import annotations

import gymnasium as gym


def _register(env_id: str, entry_point: str, **kwargs) -> None:
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=entry_point, **kwargs)


def register_envs() -> None:
    """Register every course environment (idempotent; called by ``import rlcourse``)."""
    _register("rlcourse/ASplit-v0", "rlcourse.semi_gradient.asplit:ASplitEnv")
    _register("rlcourse/APresplit-v0", "rlcourse.semi_gradient.asplit:APresplitEnv")  # kwarg aliased=True (S&B) / False
    _register("rlcourse/Baird-v0", "rlcourse.semi_gradient.baird:BairdEnv")
    # kwarg task="climb" / "detour"
    _register(
        "rlcourse/SixteenStates-v0", "rlcourse.inductive_bias.sixteen_states:SixteenStatesEnv", max_episode_steps=30
    )
    _register(
        "rlcourse/Backgammon-v0", "rlcourse.backgammon.env:BackgammonEnv"
    )  # kwarg opponent=agent (default random)
    # kwargs layout=, observation="gabor"/"image", fov_deg=
    _register("rlcourse/PlaceCellArena-v0", "rlcourse.navigation.env:PlaceCellArenaEnv", max_episode_steps=1000)
    # kwargs continuous=True/False, supersample= (samples per pixel and axis); CarRacing-v3 otherwise
    _register(
        "rlcourse/CarRacingFast-v0",
        "rlcourse.car_racing.env:CarRacingFast",
        max_episode_steps=1000,
        reward_threshold=900,
    )
    _register("rlcourse/TerrainGrid-v0", "rlcourse.apprenticeship.terrain:TerrainGridEnv")  # kwargs size=, seed=
    _register("rlcourse/Arm2-v0", "rlcourse.arm.env:ArmEnv")  # kwargs observation="state"/"image", render_mode=
