"""The arena of lecture example 2 (Strösslin et al. 2005): walls, obstacles, a goal and a Khepera-sized robot.

Lengths are in centimetres. A layout is small JSON data in ``data/arenas/NAME.json``::

    {"size": [80, 60],
     "walls":     [{"a": [x, y], "b": [x, y], "pattern": {"grey": g, "stripes": {"period": p, "contrast": c}}}, ...],
     "obstacles": [{"polygon": [[x, y], ...], "pattern": {...}}, ...],
     "goal":      {"center": [x, y], "radius": r}}

Walls and obstacle edges become pymunk static segments; the robot is a pymunk circle of diameter
≈ 5.5 cm (a Khepera) that collides with them. An action is one of ``N_ACTIONS`` = 120 directions
on a ring, θ_a = 2π a / 120; the robot turns to θ_a and tries to move a fixed step; a wall stops it
(it slides along the wall, it does not pass through). The wall patterns give each segment its own
grey level, or stripes along the segment, so that the panoramic view (``camera.py``) identifies places.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pymunk

N_ACTIONS = 120  # movement directions on a ring, 3° apart
ROBOT_RADIUS = 2.75  # cm: a Khepera is ≈ 5.5 cm across
STEP_LENGTH = 4.0  # cm moved per action
ARENA_DIR = Path(__file__).resolve().parents[2] / "data" / "arenas"
LAYOUTS = ("empty", "obstacle", "office")
_SUBSTEPS = 4  # physics sub-steps per action (collisions resolve within a step)
_SETTLE_STEPS = 2  # extra sub-steps at rest that remove the overlap of a fast contact


@dataclass
class Layout:
    """Arena geometry as data: segments (n, 2, 2), their patterns, obstacle polygons, goal disc."""

    name: str
    size: tuple[float, float]
    segments: np.ndarray  # (n_segments, 2 endpoints, xy)
    grey: np.ndarray  # (n_segments,) base grey level in [0, 1]
    stripe_period: np.ndarray  # (n_segments,) cm; inf = uniform
    stripe_contrast: np.ndarray  # (n_segments,)
    obstacles: list[np.ndarray] = field(default_factory=list)  # polygons (k, 2)
    goal_center: np.ndarray = field(default_factory=lambda: np.zeros(2))
    goal_radius: float = 7.0


def load_layout(name_or_path: str | Path) -> Layout:
    """Read a layout from ``data/arenas/<name>.json`` (or a path to such a file)."""
    path = Path(name_or_path)
    if not path.suffix:
        path = ARENA_DIR / f"{name_or_path}.json"
    spec = json.loads(path.read_text())
    segments, patterns, obstacles = [], [], []
    for wall in spec["walls"]:
        segments.append([wall["a"], wall["b"]])
        patterns.append(wall.get("pattern", {}))
    for obstacle in spec.get("obstacles", []):
        polygon = np.asarray(obstacle["polygon"], dtype=float)
        obstacles.append(polygon)
        for k in range(len(polygon)):
            segments.append([polygon[k], polygon[(k + 1) % len(polygon)]])
            patterns.append(obstacle.get("pattern", {}))
    stripes = [p.get("stripes", {}) for p in patterns]
    return Layout(
        name=spec.get("name", path.stem),
        size=tuple(float(v) for v in spec["size"]),
        segments=np.asarray(segments, dtype=float),
        grey=np.array([p.get("grey", 0.5) for p in patterns], dtype=float),
        stripe_period=np.array([s.get("period", np.inf) for s in stripes], dtype=float),
        stripe_contrast=np.array([s.get("contrast", 0.0) for s in stripes], dtype=float),
        obstacles=obstacles,
        goal_center=np.asarray(spec["goal"]["center"], dtype=float),
        goal_radius=float(spec["goal"]["radius"]),
    )


def wall_intensity(layout: Layout, segment: np.ndarray, along: np.ndarray) -> np.ndarray:
    """Grey level of the wall seen at ``along`` cm from the start of ``segment`` (vectorised).

    I = clip(g + c · sign(sin(2π s / period)), 0, 1): a uniform grey, or square-wave stripes.
    """
    period = layout.stripe_period[segment]
    phase = np.where(np.isfinite(period), np.sin(2 * np.pi * along / np.where(np.isfinite(period), period, 1.0)), 0.0)
    return np.clip(layout.grey[segment] + layout.stripe_contrast[segment] * np.sign(phase), 0.0, 1.0)


def action_direction(action: int | np.ndarray, n_actions: int = N_ACTIONS) -> np.ndarray:
    """Unit vector(s) of action a on the ring: (cos θ_a, sin θ_a), θ_a = 2π a / n_actions."""
    theta = 2 * np.pi * np.asarray(action) / n_actions
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def _inside_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule point-in-polygon for points (n, 2)."""
    x, y = points[:, 0:1], points[:, 1:2]
    x0, y0 = polygon[:, 0], polygon[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = ((y0 > y) != (y1 > y)) & (x < (x1 - x0) * (y - y0) / np.where(y1 == y0, 1e-12, y1 - y0) + x0)
    return crosses.sum(axis=1) % 2 == 1


def _distance_to_segments(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Smallest distance of each point (n, 2) to any segment (m, 2, 2)."""
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=-1).min(axis=1)


class Arena:
    """A pymunk world of static wall segments and one circular robot moving in 120 directions.

    ``position`` (cm) and ``heading`` (radians, the direction of the last move) describe the robot.
    """

    def __init__(
        self,
        layout: str | Layout = "empty",
        robot_radius: float = ROBOT_RADIUS,
        step_length: float = STEP_LENGTH,
        n_actions: int = N_ACTIONS,
    ):
        self.layout = load_layout(layout) if isinstance(layout, (str, Path)) else layout
        self.robot_radius, self.step_length, self.n_actions = robot_radius, step_length, n_actions
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.collision_slop = 0.01  # cm of overlap allowed
        self.space.collision_bias = 1e-6  # resolve overlaps within one step
        for (ax, ay), (bx, by) in self.layout.segments:
            wall = pymunk.Segment(self.space.static_body, (ax, ay), (bx, by), 0.1)
            wall.elasticity, wall.friction = 0.0, 0.0
            self.space.add(wall)
        self.body = pymunk.Body(1.0, pymunk.moment_for_circle(1.0, 0.0, robot_radius))
        self.shape = pymunk.Circle(self.body, robot_radius)
        self.shape.elasticity, self.shape.friction = 0.0, 0.0
        self.space.add(self.body, self.shape)
        self.heading = 0.0
        self.place(self.layout.goal_center + 0.0)

    # -- state ------------------------------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        return np.array(self.body.position, dtype=float)

    def place(self, position: np.ndarray, heading: float = 0.0) -> None:
        """Put the robot at ``position`` (cm) facing ``heading`` (radians), at rest."""
        self.body.position = (float(position[0]), float(position[1]))
        self.body.velocity = (0.0, 0.0)
        self.body.angular_velocity = 0.0
        self.heading = float(heading) % (2 * np.pi)
        self.space.reindex_shapes_for_body(self.body)

    def is_free(self, points: np.ndarray, clearance: float | None = None) -> np.ndarray:
        """Whether the robot fits at each point (n, 2): inside the box, off the walls, outside obstacles."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        clearance = self.robot_radius + 0.5 if clearance is None else clearance
        width, height = self.layout.size
        ok = (points[:, 0] > clearance) & (points[:, 0] < width - clearance)
        ok &= (points[:, 1] > clearance) & (points[:, 1] < height - clearance)
        ok &= _distance_to_segments(points, self.layout.segments) > clearance
        for polygon in self.layout.obstacles:
            ok &= ~_inside_polygon(points, polygon)
        return ok

    def in_goal(self, position: np.ndarray | None = None) -> bool:
        """Whether the robot's centre is inside the goal disc."""
        position = self.position if position is None else position
        return bool(np.linalg.norm(position - self.layout.goal_center) <= self.layout.goal_radius)

    def random_free_position(self, rng: np.random.Generator, outside_goal: bool = True) -> np.ndarray:
        """A uniformly drawn free position (rejection sampling), outside the goal unless told."""
        width, height = self.layout.size
        while True:
            points = rng.uniform((0, 0), (width, height), size=(64, 2))
            ok = self.is_free(points)
            if outside_goal:
                ok &= np.linalg.norm(points - self.layout.goal_center, axis=1) > self.layout.goal_radius
            if ok.any():
                return points[np.argmax(ok)]

    # -- dynamics ---------------------------------------------------------------------------------
    def move(self, action: int) -> np.ndarray:
        """Turn to direction θ_a and try a step of ``step_length``; walls stop the robot. Returns the position."""
        self.heading = 2 * np.pi * (int(action) % self.n_actions) / self.n_actions
        dt = 1.0 / _SUBSTEPS
        velocity = self.step_length * np.array([np.cos(self.heading), np.sin(self.heading)])
        # set the velocity once: a contact removes its normal part (inelastic, frictionless: slide)
        self.body.velocity = (float(velocity[0]), float(velocity[1]))
        for _ in range(_SUBSTEPS):
            self.space.step(dt)
        for _ in range(_SETTLE_STEPS):  # at rest: let the solver push the robot out of any overlap
            self.body.velocity = (0.0, 0.0)
            self.space.step(dt)
        self.body.velocity = (0.0, 0.0)
        self.body.angular_velocity = 0.0
        self.body.angle = 0.0
        return self.position

    # -- geometry helpers -------------------------------------------------------------------------
    def shortest_path_length(self, start: np.ndarray, resolution: float = 1.0) -> float:
        """Length (cm) of the shortest collision-free path from ``start`` to the goal disc.

        Straight line when it is clear; otherwise Dijkstra on an 8-connected grid of free cells.
        """
        start = np.asarray(start, dtype=float)
        goal, radius = self.layout.goal_center, self.layout.goal_radius
        distance = float(np.linalg.norm(goal - start))
        line = start + np.linspace(0, 1, max(2, int(distance / 0.5)))[:, None] * (goal - start)
        if self.is_free(line[np.linalg.norm(line - goal, axis=1) > radius], self.robot_radius).all():
            return max(0.0, distance - radius)
        return _grid_shortest_path(self, start, resolution)


def _grid_shortest_path(arena: Arena, start: np.ndarray, resolution: float) -> float:
    import heapq

    width, height = arena.layout.size
    xs, ys = np.arange(0, width, resolution), np.arange(0, height, resolution)
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    free = arena.is_free(grid, arena.robot_radius).reshape(len(xs), len(ys))
    goal = (np.linalg.norm(grid - arena.layout.goal_center, axis=1) <= arena.layout.goal_radius).reshape(free.shape)
    i0, j0 = int(round(start[0] / resolution)), int(round(start[1] / resolution))
    best = {(i0, j0): 0.0}
    queue = [(0.0, i0, j0)]
    moves = [(di, dj, resolution * np.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    while queue:
        d, i, j = heapq.heappop(queue)
        if goal[i, j]:
            return d
        if d > best.get((i, j), np.inf):
            continue
        for di, dj, cost in moves:
            ni, nj = i + di, j + dj
            if 0 <= ni < len(xs) and 0 <= nj < len(ys) and free[ni, nj] and d + cost < best.get((ni, nj), np.inf):
                best[(ni, nj)] = d + cost
                heapq.heappush(queue, (d + cost, ni, nj))
    return float("inf")


def shortest_path_steps(arena: Arena, start: np.ndarray) -> int:
    """The fewest actions that can reach the goal: ⌈shortest path length / step length⌉."""
    return int(np.ceil(arena.shortest_path_length(start) / arena.step_length - 1e-9))
