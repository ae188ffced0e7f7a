"""Hidden checks of ex6 (instructor only: never shipped, reported to students by name, verdict and hint only)."""

import numpy as np

from rlcourse.grading.checks import check, expect_array, public_checks
from rlcourse.navigation.env import PlaceCellArenaEnv
from rlcourse.navigation.gabor import default_bank, gabor_amplitudes

_public = public_checks()  # the public module's helpers


@check("q1", "an even size, a short wavelength, a wide envelope")
def hidden_kernel_more(student):
    for args in ((8, 4.0, np.pi / 4, 2.0), (21, 2.5, 1.1, 6.0), (5, 10.0, 3.0, 0.8), (16, 7.0, 0.3, 4.0)):
        _public.expect_kernel(student.gabor_kernel(*args), *args)


@check("q2", "the course's bank on a real camera view", weight=2)
def hidden_amplitudes_camera(student):
    env = PlaceCellArenaEnv("empty", observation="image")
    image, _ = env.reset(seed=3, options={"position": [22.0, 41.0], "heading": 1.0})
    bank = default_bank(image.shape, n_locations=15, n_wavelengths=3, n_orientations=4)
    expect_array(
        student.gabor_amplitudes(image, bank.kernels, bank.locations),
        gabor_amplitudes(image, bank.kernels, bank.locations),
        **_public.TOL,
        call="a 32 x 360 camera image (float32), 12 kernels 17 x 17, 15 locations on the horizon row",
    )


@check("q2", "random complex kernels, more locations, a wide image")
def hidden_amplitudes_random(student):
    rng = np.random.default_rng(120)
    image = rng.random((24, 200))
    kernels = rng.normal(size=(5, 7, 7)) + 1j * rng.normal(size=(5, 7, 7))
    locations = np.stack([rng.integers(3, 21, 12), rng.integers(0, 200, 12)], axis=1)
    locations[:2, 1] = [0, 199]
    _public.expect_amplitudes(
        student,
        image,
        _public.bank_case(size=7),
        locations,
        call="a 24 x 200 image, 6 Gabor kernels 7 x 7, 12 random locations",
    )
    expect_array(
        student.gabor_amplitudes(image, kernels, locations),
        gabor_amplitudes(image, kernels, locations),
        call="a 24 x 200 image, 5 random complex kernels 7 x 7, 12 random locations",
        **_public.TOL,
    )


@check("q3", "camera views: the robot's turn", weight=2)
def hidden_rotation_camera(student):
    env = PlaceCellArenaEnv("empty", observation="image")
    bank = default_bank((32, 360), n_wavelengths=3, n_orientations=4)
    first, _ = env.reset(options={"position": [30.0, 20.0], "heading": 0.0})
    view0 = gabor_amplitudes(first, bank.kernels, bank.locations)
    for degrees in (72, -40, 160):
        turned, _ = env.reset(options={"position": [30.0, 20.0], "heading": np.deg2rad(degrees)})
        view1 = gabor_amplitudes(turned, bank.kernels, bank.locations)
        _public.expect_rotation(
            student, view1, view0, call=f"Gabor views (45, 12) at one place, the second turned by {degrees} degrees"
        )


@check("q3", "other shapes: one feature per azimuth, two feature axes, a single azimuth")
def hidden_rotation_shapes(student):
    rng = np.random.default_rng(130)
    one = rng.random(30)
    _public.expect_rotation(student, one, np.roll(one, 11), call="1-d views of length 30, stored = np.roll(view, 11)")
    two = rng.random((20, 3, 4))
    stored = np.roll(two, 17, axis=0) + 0.01 * rng.normal(size=two.shape)
    _public.expect_rotation(student, two, stored, call="views (20, 3, 4), stored = np.roll(view, 17, axis=0) + noise")
    single = rng.random((1, 5))
    _public.expect_rotation(student, single, single + 0.1, call="views (1, 5): only shift 0")


@check("q4", "other thresholds and population sizes")
def hidden_recruit_more(student):
    rng = np.random.default_rng(140)
    for threshold, min_active, n in ((0.2, 10, 500), (0.9, 1, 50), (0.5, 3, 3), (0.3, 10, 9), (0.1, 0, 5)):
        phi = rng.random(n) ** 3
        _public.expect_recruit(
            student,
            phi,
            threshold,
            min_active,
            call=f"{n} random activities, threshold {threshold}, min_active {min_active}",
            hint=_public._FEWER,
        )


@check("q5", "other ring sizes, wide widths, the ends of the ring", weight=2)
def hidden_ring_more(student):
    for n_actions, action, width in (
        (36, 0, 4.0),
        (36, 35, 10.0),
        (120, 119, 3.0),
        (120, 0, 25.0),
        (7, 3, 0.0),
        (12, 6, 2.0),
    ):
        w, phi = _public.update_case(150 + n_actions + action, n_actions=n_actions, n_cells=3)
        _public.expect_ring(
            student,
            w,
            phi,
            action,
            0.9,
            0.25,
            width,
            call=f"weights ({n_actions}, 3), action {action}, delta 0.9, alpha 0.25, width {width:g}",
        )
