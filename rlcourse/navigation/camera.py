"""A panoramic grey-level camera: every column is one ray cast against the arena's wall segments.

Column c looks at azimuth  α_c = heading + fov/2 − (c + ½)·fov/width  (left to right = clockwise),
so turning the robot by k columns' worth of angle shifts the image circularly by k columns (exactly so
for fov = 360°). A ray o + t·d meets segment a + u·(b − a) where

    t = (a − o) × e / (d × e),   u = (a − o) × d / (d × e),   e = b − a,   t > 0, 0 ≤ u ≤ 1,

and the nearest hit gives the wall's pattern (its grey level, or stripes along the wall) and its
distance D. The wall, of height H, seen from a camera at height h, covers the elevations
atan(−h/D) … atan((H − h)/D): near walls fill the column, far walls are a thin band at the horizon.
Above is a bright sky, below a mid-grey floor. All rays and segments are handled at once (numpy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rlcourse.navigation.arena import Layout, wall_intensity

SKY, FLOOR = 0.95, 0.4


@dataclass(frozen=True)
class Camera:
    """Panoramic camera geometry. ``fov_deg`` is configurable (lecture: real robot 240°, simulated 280°–360°)."""

    fov_deg: float = 360.0
    width: int = 360  # columns (azimuth samples)
    height: int = 32  # rows (elevation samples)
    vfov_deg: float = 60.0  # vertical field of view, centred on the horizon
    wall_height: float = 15.0  # cm
    camera_height: float = 3.0  # cm above the floor

    def __post_init__(self):
        if not 0 < self.fov_deg <= 360:
            raise ValueError("fov_deg must lie in (0, 360]")

    @property
    def column_step(self) -> float:
        """Azimuth between neighbouring columns, radians."""
        return np.deg2rad(self.fov_deg) / self.width

    def azimuths(self, heading: float) -> np.ndarray:
        """World angle α_c of every column for a robot facing ``heading`` (radians)."""
        half = np.deg2rad(self.fov_deg) / 2
        return heading + half - (np.arange(self.width) + 0.5) * self.column_step

    def elevations(self) -> np.ndarray:
        """Elevation of every row, top row highest (radians)."""
        half = np.deg2rad(self.vfov_deg) / 2
        return half - (np.arange(self.height) + 0.5) * (2 * half / self.height)


def cast_rays(segments: np.ndarray, origin: np.ndarray, angles: np.ndarray):
    """Nearest hit of each ray: (segment index, distance, distance along the segment from its start).

    Rays that hit nothing (only possible in an open layout) get index −1 and distance inf.
    """
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)[:, None, :]  # (rays, 1, 2)
    a = segments[None, :, 0, :]  # (1, segs, 2)
    e = segments[None, :, 1, :] - a
    ao = a - origin
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]  # d × e
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ao[..., 0] * e[..., 1] - ao[..., 1] * e[..., 0]) / denom
        u = (ao[..., 0] * d[..., 1] - ao[..., 1] * d[..., 0]) / denom
    t = np.where((np.abs(denom) > 1e-12) & (t > 1e-9) & (u >= 0) & (u <= 1), t, np.inf)
    index = np.argmin(t, axis=1)
    rows = np.arange(len(angles))
    distance = t[rows, index]
    along = u[rows, index] * np.linalg.norm(e[0, index], axis=1)
    return np.where(np.isfinite(distance), index, -1), distance, along


def panoramic_view(layout: Layout, position: np.ndarray, heading: float, camera: Camera = Camera()) -> np.ndarray:
    """The grey-level panorama (height, width) in [0, 1] seen from ``position`` facing ``heading``."""
    index, distance, along = cast_rays(layout.segments, np.asarray(position, dtype=float), camera.azimuths(heading))
    hit = index >= 0
    intensity = np.where(hit, wall_intensity(layout, np.maximum(index, 0), along), SKY)
    distance = np.where(hit, distance, np.inf)
    top = np.arctan2(camera.wall_height - camera.camera_height, distance)  # (width,)
    bottom = np.arctan2(-camera.camera_height, distance)
    elevation = camera.elevations()[:, None]  # (height, 1)
    image = np.where(elevation > top, SKY, np.where(elevation < bottom, FLOOR, intensity[None, :]))
    return image.astype(np.float32)
