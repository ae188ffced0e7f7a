"""Arena of lecture example 2: pymunk walls stop a Khepera-sized robot moving in 120 directions."""

import numpy as np
import pytest

from rlcourse.navigation import arena as na


@pytest.mark.parametrize("name", na.LAYOUTS)
def test_layouts_load_with_distinct_wall_patterns(name):
    layout = na.load_layout(name)
    assert layout.size == (80.0, 60.0)
    assert layout.segments.shape[1:] == (2, 2) and len(layout.segments) >= 4
    outer = list(zip(layout.grey[:4], layout.stripe_period[:4]))
    assert len(set(outer)) == 4  # the four outer walls look different
    assert 0 < layout.goal_radius < 10


def test_action_ring_directions():
    d = na.action_direction(np.arange(na.N_ACTIONS))
    assert d.shape == (120, 2)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    np.testing.assert_allclose(d[0], [1, 0], atol=1e-12)
    np.testing.assert_allclose(d[30], [0, 1], atol=1e-12)  # 30 actions = 90°


def test_free_move_is_one_step_in_the_chosen_direction():
    arena = na.Arena("empty")
    arena.place(np.array([40.0, 30.0]))
    position = arena.move(10)  # 30°
    np.testing.assert_allclose(position - [40, 30], na.STEP_LENGTH * na.action_direction(10), atol=1e-6)
    assert arena.heading == pytest.approx(np.pi / 6)


@pytest.mark.parametrize("name", na.LAYOUTS)
def test_robot_never_passes_through_walls(name):
    arena = na.Arena(name)
    rng = np.random.default_rng(0)
    arena.place(arena.random_free_position(rng))
    positions = []
    for action in rng.integers(0, na.N_ACTIONS, size=1500):
        positions.append(arena.move(int(action)))
    positions = np.array(positions)
    assert arena.is_free(positions, clearance=na.ROBOT_RADIUS - 0.05).all()


def test_wall_stops_the_robot():
    arena = na.Arena("empty")
    arena.place(np.array([40.0, 30.0]))
    for _ in range(20):
        arena.move(0)  # straight into the east wall
    x, y = arena.position
    assert x == pytest.approx(80 - na.ROBOT_RADIUS - 0.1, abs=0.05) and y == pytest.approx(30.0)


def test_obstacle_blocks_and_lengthens_the_shortest_path():
    empty, blocked = na.Arena("empty"), na.Arena("obstacle")
    start = np.array([45.0, 12.0])
    straight = np.linalg.norm(blocked.layout.goal_center - start) - blocked.layout.goal_radius
    assert empty.shortest_path_length(start) == pytest.approx(np.linalg.norm(empty.layout.goal_center - start) - 7.0)
    assert blocked.shortest_path_length(start) > straight + 3
    blocked.place(np.array([45.0, 15.0]))
    for _ in range(10):
        blocked.move(30)  # north, into the block
    assert blocked.position[1] < 25 - na.ROBOT_RADIUS + 0.05
    assert not blocked.is_free(np.array([[45.0, 30.0]]))[0]  # inside the block


def test_random_free_positions_are_free_and_outside_the_goal():
    arena = na.Arena("office")
    rng = np.random.default_rng(1)
    points = np.array([arena.random_free_position(rng) for _ in range(50)])
    assert arena.is_free(points).all()
    assert (np.linalg.norm(points - arena.layout.goal_center, axis=1) > arena.layout.goal_radius).all()


def test_shortest_path_steps_empty_arena():
    arena = na.Arena("empty")
    start = arena.layout.goal_center - np.array([20.0 + arena.layout.goal_radius, 0.0])
    assert na.shortest_path_steps(arena, start) == 5  # 20 cm / 4 cm
