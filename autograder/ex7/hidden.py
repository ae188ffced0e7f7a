"""Hidden checks of ex7 (instructor only: never shipped, reported to students by name, verdict and hint only)."""

import numpy as np

from rlcourse.car_racing.genetic import elites, select_parents
from rlcourse.car_racing.wrappers import preprocess
from rlcourse.grading.checks import check, expect, expect_array, expect_close, public_checks

_public = public_checks()  # the public module's helpers
TORCH_TOL = _public.TORCH_TOL


def _car_racing_frames(n=3):
    """Frames of rlcourse/CarRacingFast-v0 after the zoom, a random policy, in this process."""
    import gymnasium as gym

    import rlcourse.envs  # noqa: F401  (registers rlcourse/CarRacingFast-v0)

    env = gym.make("rlcourse/CarRacingFast-v0")
    frame, _ = env.reset(seed=7)
    rng = np.random.default_rng(7)
    frames = []
    for t in range(50 + 10 * n):
        frame, *_ = env.step(np.array([rng.uniform(-1, 1), 0.4, 0.0], dtype=np.float32))
        if t >= 50 and t % 10 == 0:
            frames.append(frame)
    env.close()
    return frames


@check("q1", "real CarRacing frames, the indicator bar cut off", weight=2)
def hidden_preprocess_frames(student):
    for i, frame in enumerate(_car_racing_frames()):
        call = f"preprocess(CarRacing frame {i}, seed 7)"
        got = _public.expect_frame(student, frame, call, "")
        _public.expect_gray(got, preprocess(frame), call, "")


@check("q1", "gray values that round up and down")
def hidden_preprocess_rounding(student):
    frame = np.zeros((96, 96, 3), dtype=np.uint8)
    frame[..., 0] = np.arange(96, dtype=np.uint8)[None, :] * 2  # R = 2 x column: 0.299 R has every fraction
    frame[..., 2] = np.arange(96, dtype=np.uint8)[:, None]  # B = row
    call = "preprocess(R = 2 x column, G = 0, B = row)"
    _public.expect_gray(_public.expect_frame(student, frame, call, ""), preprocess(frame), call, "")


@check("q2", "bigger networks, tau = 0: nothing moves; repeated updates converge")
def hidden_soft_more(student):
    target, online = _public.soft_case(110, hidden=(16, 16))
    for tau in (0.0, 0.3):
        _public.expect_soft(
            _public.soft_probe(student, target, online, tau),
            _public.soft_reference(target, online, tau),
            online,
            f"soft_update(critic 4-16-16-1, tau={tau})",
        )
    target, online = _public.soft_case(111, kind="actor")
    got = _public.soft_probe(student, target, online, 0.5, kind="actor", requires_grad=True)
    _public.expect_soft(got, _public.soft_reference(target, online, 0.5, kind="actor"), online, "actors, tau 0.5")
    expect(not any(got["grad_fn"]), "target parameters carry autograd history", call="actors, tau 0.5")


@check("q3", "random batches, several gammas, bigger networks")
def hidden_target_random(student):
    for seed, gamma, n_terminal in ((120, 0.0, 3), (121, 0.99, 0), (122, 1.0, 5)):
        case = _public.target_case(seed, n=32, n_terminal=n_terminal, gamma=gamma, hidden=(16, 16))
        got = _public.target_probe(student, case)
        expect_array(got["y"], _public.target_reference(case)["y"], call=f"32 transitions, gamma {gamma}", **TORCH_TOL)
        expect(not got["requires_grad"], "y carries an autograd graph", call=f"32 transitions, gamma {gamma}")


@check("q4", "bigger batch and networks: value and policy gradient")
def hidden_loss_more(student):
    for seed in (130, 131):
        case = _public.loss_case(seed, n=64, hidden=(16, 16))
        got, want = _public.loss_probe(student, case), _public.loss_reference(case)
        expect_close(got["value"], want["value"], call="64 states, 16-16 networks", **TORCH_TOL)
        _public.expect_policy_gradient(got, want, "64 states, 16-16 networks")


@check("q5", "larger populations, negative fitness, n = 1 and n = all")
def hidden_select_more(student):
    rng = np.random.default_rng(140)
    fitness = np.round(rng.normal(size=20) * 3)  # many ties
    for n in (1, 7, 20):
        got = _public._indices(student.select_parents(fitness, n), n, f"select_parents(20 fitnesses, {n})")
        expect_array(got, select_parents(fitness, n), call=f"select_parents(20 rounded fitnesses, {n})", atol=0, rtol=0)
    population = rng.normal(size=(20, 7))
    for n in (1, 4):
        got = student.elites(population, fitness, n)
        expect_array(
            got, elites(population, fitness, n), call=f"elites(population (20, 7), fitness, {n})", atol=0, rtol=0
        )
