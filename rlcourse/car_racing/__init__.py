"""Lecture part 7, the environment: CarRacing made fast, its preprocessing and handcrafted features.

``env`` is ``rlcourse/CarRacingFast-v0``, gymnasium's CarRacing-v3 whose 96 × 96 ``state_pixels`` frame is drawn
by ``render`` (numpy and numba, pygame's fill rules in ``raster``) instead of pygame's large surface; ``wrappers``
holds grayscale, crop, frame skip, the DQN report's Ch. 7 edge compression and grass detection and its Table B.2
actions; ``features`` the continuous-actions thesis' handcrafted state features.
"""

from rlcourse.car_racing.env import CarRacingFast
from rlcourse.car_racing.features import CarFeatures, car_features
from rlcourse.car_racing.wrappers import (
    FIVE_ACTIONS,
    FOUR_ACTIONS,
    Crop,
    DiscreteActions,
    EdgeCompression,
    FrameSkip,
    GrassPenalty,
    Grayscale,
    canny_edges,
    grayscale,
)

__all__ = [
    "CarRacingFast",
    "CarFeatures",
    "car_features",
    "FIVE_ACTIONS",
    "FOUR_ACTIONS",
    "Crop",
    "DiscreteActions",
    "EdgeCompression",
    "FrameSkip",
    "GrassPenalty",
    "Grayscale",
    "canny_edges",
    "grayscale",
]
