"""The camera image of the arm: a top-down RGB raster of the square around the base that the arm can reach.

Colours as in the thesis's figures: a green base, a blue star for the target; the links are light grey and drawn
over the target, so the end effector can hide part of it (the occlusion §5.1 discusses). Pixel (row, col) sees
the world point at its centre; row 0 is the top (largest y). Masks are built from the pixel axes by broadcasting
(rows × columns), which keeps one image near 0.1 ms.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from rlcourse.arm.model import BASE, LINK_LENGTH, LINK_WIDTH, joint_positions

IMAGE_SIZE = 64
HALF_EXTENT = 2 * LINK_LENGTH + 1.0  # the view is BASE ± this in x and y: the whole reachable disc
BACKGROUND = (20, 20, 30)
BASE_COLOUR = (40, 180, 60)
LINK_COLOUR = (200, 200, 200)
TARGET_COLOUR = (40, 90, 255)
STAR_RADII = (2.0, 0.9)  # outer and inner radius of the five-pointed star
BASE_HALF_SIZE = 1.0  # GPS's 2 × 2 base square


@cache
def pixel_axes(size: int = IMAGE_SIZE) -> tuple[np.ndarray, np.ndarray]:
    """World x of every pixel column (size,) and world y of every pixel row (size,), cached and read-only."""
    scale = 2 * HALF_EXTENT / size
    offsets = (np.arange(size) + 0.5) * scale - HALF_EXTENT
    xs, ys = BASE[0] + offsets, BASE[1] - offsets
    xs.flags.writeable = ys.flags.writeable = False
    return xs, ys


def world_to_pixel(point, size: int = IMAGE_SIZE) -> tuple[int, int]:
    """(row, col) of the pixel that sees a world point."""
    scale = 2 * HALF_EXTENT / size
    col = int(np.floor((point[0] - BASE[0] + HALF_EXTENT) / scale))
    row = int(np.floor((BASE[1] + HALF_EXTENT - point[1]) / scale))
    return row, col


def _near_segment(size: int, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """Pixels within ``radius`` of the segment ab: |p − (a + t (b − a))| ≤ r with t = clip((p − a)·(b − a) / |b − a|²)."""
    xs, ys = pixel_axes(size)
    ab = b - a
    rx, ry = (xs - a[0])[None, :], (ys - a[1])[:, None]
    t = np.clip((rx * ab[0] + ry * ab[1]) / (ab @ ab), 0.0, 1.0)
    return (rx - t * ab[0]) ** 2 + (ry - t * ab[1]) ** 2 <= radius**2


def _in_star(size: int, centre: np.ndarray) -> np.ndarray:
    """A five-pointed star: the radius falls linearly from outer to inner between a point and the next notch."""
    outer, inner = STAR_RADII
    xs, ys = pixel_axes(size)
    rx, ry = (xs - centre[0])[None, :], (ys - centre[1])[:, None]
    r2 = rx**2 + ry**2
    near = r2 <= outer**2  # only these pixels need an angle
    rows, cols = np.nonzero(near)
    angle = np.arctan2(rx[0, cols], ry[rows, 0])  # 0 = up, so a point of the star points up
    phase = np.abs(((angle * 5 / (2 * np.pi)) % 1.0) * 2 - 1)  # 1 at a point, 0 at a notch
    near[rows, cols] = np.sqrt(r2[rows, cols]) <= inner + (outer - inner) * phase
    return near


def render_arm(angles, target, size: int = IMAGE_SIZE) -> np.ndarray:
    """The RGB uint8 image (size, size, 3) of the arm at joint angles (a1, a2) with the target star at ``target``."""
    angles, target = np.asarray(angles, dtype=float), np.asarray(target, dtype=float)
    if angles.shape != (2,) or target.shape != (2,):
        raise ValueError(f"render_arm takes two joint angles and a 2-D target, got {angles!r} and {target!r}")
    xs, ys = pixel_axes(size)
    image = np.empty((size, size, 3), np.uint8)
    image[:] = BACKGROUND
    image[_in_star(size, target)] = TARGET_COLOUR
    in_base = (np.abs(ys - BASE[1]) <= BASE_HALF_SIZE)[:, None] & (np.abs(xs - BASE[0]) <= BASE_HALF_SIZE)[None, :]
    image[in_base] = BASE_COLOUR
    elbow, tip = joint_positions(angles)
    # a link is at least one pixel wide, so a thin arm does not vanish between pixel centres
    radius = max(LINK_WIDTH / 2, HALF_EXTENT / size)
    for a, b in ((BASE, elbow), (elbow, tip)):
        image[_near_segment(size, a, b, radius)] = LINK_COLOUR
    return image
