"""Public checks of ex6 (shipped to students). The references run here, in the checker's process."""

import numpy as np

from rlcourse.grading.checks import check, expect, expect_array, expect_equal
from rlcourse.navigation.action_cells import ring_update
from rlcourse.navigation.check import (
    EARLY,
    FACTOR,
    LATE,
    LEARNING_CONFIG,
    LEARNING_SEEDS,
    MAX_TRIAL_STEPS,
    Q6_FUNCTIONS,
    RING_RULE,
    learning_check,
    verdict,
    wired_functions,
)
from rlcourse.navigation.gabor import gabor_amplitudes, gabor_kernel, patch_indices
from rlcourse.navigation.view_cells import best_rotation, should_recruit

# float64 throughout: the course's float32 fast paths differ from the exact sums by ~1e-7, so these
# tolerances also tell an answer that calls them apart from one that computes the formula.
TOL = dict(atol=1e-12, rtol=1e-9)
DIST_TOL = dict(atol=1e-7, rtol=1e-9)  # a distance of 0 computed through |a|^2 + |b|^2 - 2ab is ~1e-8


# ---------------------------------------------------------------- q1 gabor_kernel


def _kernel_diagnosis(got, size, wavelength, orientation, sigma) -> str:
    """The hint for a wrong kernel: which common mistake it matches, if any."""
    ref = gabor_kernel(size, wavelength, orientation, sigma)
    if not np.iscomplexobj(got):
        return "the kernel must be complex: the cosine filter is its real part, the sine filter its imaginary part"
    variants = {
        "the orientation is in radians (you converted it as if it were degrees)": gabor_kernel(
            size, wavelength, np.deg2rad(orientation), sigma
        ),
        "sigma sets the Gaussian envelope and the wavelength the plane wave: they are swapped": gabor_kernel(
            size, sigma, orientation, wavelength
        ),
        "x is the column offset and y the row offset (entry [r, c] has x = c - centre): rows and columns are swapped": ref.T,
        "the envelope is normalised by 1 / (2 pi sigma^2)": ref * (2 * np.pi * sigma**2),
        "the centre of the kernel is (size - 1) / 2, also for an even size": np.roll(ref, (-1, -1), axis=(0, 1))
        if size % 2 == 0
        else None,
    }
    for hint, wrong in variants.items():
        if (
            wrong is not None
            and got.shape == ref.shape
            and (np.allclose(got, wrong, **TOL) or np.allclose(got, np.conj(wrong), **TOL))
        ):
            return hint
    if got.shape == ref.shape and np.allclose(np.abs(got), np.abs(ref), **TOL):
        return "the envelope is right but the plane wave is not: exp(i 2 pi (x cos(theta) + y sin(theta)) / lambda)"
    return (
        "g = exp(-(x^2 + y^2) / (2 sigma^2)) / (2 pi sigma^2) * exp(1j * 2 pi (x cos(theta) + y sin(theta)) / lambda)"
    )


def expect_kernel(got, size, wavelength, orientation, sigma):
    """``got`` must be the reference kernel or its complex conjugate (same amplitudes)."""
    ref = gabor_kernel(size, wavelength, orientation, sigma)
    call = f"gabor_kernel({size}, {wavelength:g}, {orientation:.4g}, {sigma:g})"
    got_array = np.asarray(got) if isinstance(got, (np.ndarray, list, tuple)) else got
    if (
        isinstance(got_array, np.ndarray)
        and got_array.shape == ref.shape
        and np.iscomplexobj(got_array)
        and np.allclose(got_array, np.conj(ref), **TOL)
    ):
        return
    hint = (
        _kernel_diagnosis(got_array, size, wavelength, orientation, sigma)
        if isinstance(got_array, np.ndarray)
        else "return a complex numpy array of shape (size, size)"
    )
    expect_array(got_array, ref, call=call, hint=hint, **TOL)


KERNEL_CASES = [(9, 4.0, 0.0, 2.0), (15, 6.0, np.pi / 6, 3.0), (17, 3.5, 2 * np.pi / 3, 1.96), (11, 8.0, 2.0, 2.5)]


@check("q1", "several wavelengths, orientations and widths", weight=2)
def kernel_cases(student):
    for args in KERNEL_CASES:
        expect_kernel(student.gabor_kernel(*args), *args)


@check("q1", "orientation in radians: theta = pi/2 makes the stripes horizontal")
def kernel_vertical_wave(student):
    args = (13, 5.0, np.pi / 2, 2.5)
    expect_kernel(student.gabor_kernel(*args), *args)


# ---------------------------------------------------------------- q2 gabor_amplitudes


def image_case(seed, shape=(32, 90)):
    """A smooth random grey-level image (blurred noise in [0, 1]), like a small panorama."""
    rng = np.random.default_rng(seed)
    noise = rng.random(shape)
    kernel = np.exp(-0.5 * (np.arange(-3, 4) / 1.5) ** 2)
    smooth = np.apply_along_axis(lambda r: np.convolve(np.r_[r[-3:], r, r[:3]], kernel, "valid"), 1, noise)
    return (smooth - smooth.min()) / (smooth.max() - smooth.min())


def bank_case(size=9, wavelengths=(3.0, 6.0), n_orientations=3):
    return np.stack(
        [
            gabor_kernel(size, lam, np.pi * k / n_orientations, 0.56 * lam)
            for lam in wavelengths
            for k in range(n_orientations)
        ]
    )


def _amplitude_hint(got, image, kernels, locations) -> str:
    h = (kernels.shape[-1] - 1) // 2
    flat_kernels = kernels.reshape(len(kernels), -1).T

    def complex_response(locs):
        rows, cols = patch_indices(image.shape, locs, kernels.shape[-1])
        return image[rows, cols].reshape(len(locs), -1) @ flat_kernels

    response = complex_response(locations)
    if isinstance(got, np.ndarray) and got.shape == response.shape:
        if np.allclose(got, response.real, **TOL) or np.allclose(got, np.abs(response.real), **TOL):
            return (
                "keep the amplitude |r| = sqrt(cos^2 + sin^2) of the complex response, not its real part (the "
                "cosine filter alone): np.abs(patches @ kernels.T)"
            )
        if np.allclose(got, np.abs(response) ** 2, **TOL):
            return "the amplitude is |r|, not |r|^2"
        swapped = locations[:, ::-1]
        if swapped[:, 0].max() + h < image.shape[0] and np.allclose(got, np.abs(complex_response(swapped)), **TOL):
            return "locations are (row, column) pairs: locations[:, 0] is the row"
    return (
        "r_lk = sum over the patch centred on (row_l, col_l) of I(row + v, col + u) * kernel_k[v + h, u + h], "
        "columns modulo the image width; return np.abs(r) of shape (n_locations, n_kernels)"
    )


def expect_amplitudes(student, image, kernels, locations, call):
    got = student.gabor_amplitudes(image, kernels, locations)
    expect_array(
        got,
        gabor_amplitudes(image, kernels, locations),
        call=call,
        hint=_amplitude_hint(got, image, kernels, locations),
        **TOL,
    )


@check("q2", "one kernel at one location")
def amplitudes_one(student):
    image = image_case(0)
    expect_amplitudes(
        student,
        image,
        bank_case(wavelengths=(4.0,), n_orientations=1),
        np.array([[16, 40]]),
        call="a 32 x 90 image, one kernel (9 x 9, lambda 4, theta 0), location (16, 40)",
    )


@check("q2", "a bank of kernels at several locations: shape (n_locations, n_kernels)", weight=2)
def amplitudes_bank(student):
    image = image_case(1)
    locations = np.array([[16, 20], [10, 45], [20, 60], [16, 33], [12, 8]])
    expect_amplitudes(
        student,
        image,
        bank_case(),
        locations,
        call="a 32 x 90 image, 6 kernels (9 x 9), 5 (row, column) locations away from the borders",
    )


@check("q2", "columns wrap around the circular panorama")
def amplitudes_wrap(student):
    image = image_case(2)
    locations = np.array([[16, 0], [16, 2], [14, 89], [18, 86]])
    expect_amplitudes(
        student,
        image,
        bank_case(),
        locations,
        call="a 32 x 90 image, 6 kernels (9 x 9), locations in columns 0, 2, 89, 86 (the patches cross "
        "the left/right edge)",
    )


# ---------------------------------------------------------------- q3 best_rotation


def _rotation_answer(got, call):
    expect(
        isinstance(got, (tuple, list)) and len(got) == 2,
        f"expected a pair (shift, distance), got {got!r:.80}",
        call=call,
        hint="return shift, distance",
    )
    shift, distance = got
    expect(
        isinstance(shift, (int, np.integer)) and not isinstance(shift, bool),
        f"the shift must be an int, got {shift!r:.40}",
        call=call,
        hint="int(np.argmin(...))",
    )
    expect(
        isinstance(distance, (int, float, np.floating, np.integer)) and not isinstance(distance, bool),
        f"the distance must be a float, got {distance!r:.40}",
        call=call,
        hint="float(...)",
    )
    return int(shift), float(distance)


def expect_rotation(student, view, stored, call, hint=""):
    shift, distance = _rotation_answer(student.best_rotation(view, stored), call)
    want_shift, want_distance = best_rotation(view, stored)
    n = len(view)
    if shift != want_shift and (n - shift) % n == want_shift:
        hint = (
            "the shift goes the other way: s is the shift of `view` (np.roll(view, s, axis=0)) that matches "
            "`stored`, not the shift of `stored` that matches `view`"
        )
    expect_equal(
        shift,
        want_shift,
        call=call,
        hint=hint
        or "try every s in range(n) and keep the one with the "
        "smallest np.linalg.norm(np.roll(view, s, axis=0) - stored)",
    )
    expect_array(
        distance,
        want_distance,
        call=call + " (the distance)",
        **DIST_TOL,
        hint="the distance is the Euclidean norm over all entries at the best shift",
    )


def views_case(seed, n=45, m=6):
    rng = np.random.default_rng(seed)
    return rng.random((n, m))


@check("q3", "a rolled copy: the shift, distance 0", weight=2)
def rotation_rolled(student):
    view = views_case(30)
    for k in (7, 30):
        expect_rotation(
            student,
            view,
            np.roll(view, k, axis=0),
            call=f"view (45, 6) random, stored = np.roll(view, {k}, axis=0) (answer ({k}, 0.0))",
        )


@check("q3", "a noisy rolled copy: the distance at the best shift")
def rotation_noisy(student):
    view = views_case(31)
    stored = np.roll(view, 12, axis=0) + 0.05 * np.random.default_rng(32).normal(size=view.shape)
    expect_rotation(student, view, stored, call="stored = np.roll(view, 12, axis=0) + noise, (45, 6)")


@check("q3", "ties: the smallest of equally good shifts")
def rotation_ties(student):
    period = views_case(33, n=15)
    view = np.tile(period, (3, 1))  # period 15: shifts 5, 20 and 35 all match exactly
    expect_rotation(
        student,
        view,
        np.roll(view, 20, axis=0),
        call="a view (45, 6) of period 15, stored = np.roll(view, 20, axis=0) (shifts 5, 20, 35 fit)",
        hint="when several shifts fit equally well return the smallest (np.argmin returns the first)",
    )


# ---------------------------------------------------------------- q4 should_recruit


def expect_recruit(student, activities, threshold, min_active, call, hint):
    got = student.should_recruit(activities, threshold, min_active)
    want = should_recruit(activities, threshold, min_active)
    expect(
        isinstance(got, (bool, np.bool_)), f"expected True or False, got {got!r:.40}", call=call, hint="return a bool"
    )
    expect(bool(got) == want, f"expected {want}, got {bool(got)}", call=call, hint=hint)


_FEWER = "recruit when FEWER than min_active cells are active: np.count_nonzero(activities > threshold) < min_active"


@check("q4", "few or many strongly active cells", weight=2)
def recruit_counts(student):
    rng = np.random.default_rng(40)
    for n_active in (0, 3, 9, 10, 11, 25):
        phi = np.r_[rng.uniform(0.6, 1.0, n_active), rng.uniform(0.0, 0.4, 30)]
        rng.shuffle(phi)
        expect_recruit(
            student,
            phi,
            0.5,
            10,
            call=f"{n_active} of {len(phi)} activities above 0.5, threshold 0.5, min_active 10",
            hint=_FEWER,
        )


@check("q4", "an activity equal to the threshold is not above it", weight=2)
def recruit_strict(student):
    phi = np.r_[np.full(10, 0.5), np.full(5, 0.1)]
    expect_recruit(
        student,
        phi,
        0.5,
        10,
        call="10 activities equal to the threshold 0.5, min_active 10",
        hint="count activities strictly above the threshold (>), not >=",
    )


@check("q4", "no view cells yet: recruit")
def recruit_empty(student):
    expect_recruit(
        student,
        np.zeros(0),
        0.5,
        10,
        call="activities = np.zeros(0) (no cells yet)",
        hint="with no cells, fewer than min_active respond",
    )


# ---------------------------------------------------------------- q5 ring_update


def update_case(seed, n_actions=120, n_cells=4):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n_actions, n_cells)), rng.uniform(0.1, 1.0, n_cells)


def _ring_hint(got, weights, activity, action, delta, alpha, width) -> str:
    n = len(weights)
    a = np.arange(n)
    if not (isinstance(got, np.ndarray) and got.shape == weights.shape) or width <= 0:
        return (
            "the new weights are weights + alpha * delta * G[:, None] * activity[None, :], shape (n_actions, n_cells); with "
            "width 0 only the chosen action changes"
        )
    step = alpha * delta * np.asarray(activity)[None, :]
    wrong = {
        "0 and n - 1 are neighbours: the distance on the ring is min(|a - a*|, n - |a - a*|), not |a - a*|": np.abs(
            a - action
        ),
        "(a - a*) % n is the distance going one way round the ring only; use min(|a - a*|, n - |a - a*|)": (a - action)
        % n,
        "the Gaussian is in the distance to the chosen action a*, not in the action index a": a,
    }
    for hint, d in wrong.items():
        if np.allclose(got, weights + np.exp(-(d**2) / (2 * width**2))[:, None] * step, **TOL):
            return hint
    d = np.minimum(np.abs(a - action) % n, n - np.abs(a - action) % n)
    if np.allclose(got, weights + np.exp(-(d**2) / (2 * width))[:, None] * step, **TOL) or np.allclose(
        got, weights + np.exp(-(d**2) / width**2)[:, None] * step, **TOL
    ):
        return "G = exp(-d^2 / (2 width^2)): width is the standard deviation of the Gaussian"
    return "w(a) + alpha delta G(a, a*) phi for every action a, with G = exp(-d^2 / (2 width^2))"


def expect_ring(student, weights, activity, action, delta, alpha, width, call):
    got = student.ring_update(weights, activity, action, delta, alpha, width)
    expect_array(
        got,
        ring_update(weights, activity, action, delta, alpha, width),
        call=call,
        hint=_ring_hint(got, weights, activity, action, delta, alpha, width),
        **TOL,
    )


@check("q5", "the chosen action and its neighbours learn, Gaussian in the ring distance")
def ring_middle(student):
    w, phi = update_case(50)
    expect_ring(student, w, phi, 60, 0.7, 0.5, 3.0, call="weights (120, 4), action 60, delta 0.7, alpha 0.5, width 3")


@check("q5", "the ring wraps around: 0 and 119 are neighbours", weight=2)
def ring_wraps(student):
    w, phi = update_case(51)
    for action in (1, 118):
        expect_ring(
            student,
            w,
            phi,
            action,
            -0.4,
            0.3,
            3.0,
            call=f"weights (120, 4), action {action}, delta -0.4, alpha 0.3, width 3",
        )


@check("q5", "width 0: only the chosen action learns")
def ring_width_zero(student):
    w, phi = update_case(52)
    expect_ring(student, w, phi, 17, 1.5, 0.2, 0.0, call="weights (120, 4), action 17, delta 1.5, alpha 0.2, width 0")


@check("q5", "returns the new weights and leaves its input unchanged")
def ring_pure(student):
    w, phi = update_case(53)
    call = "weights (120, 4), action 5, delta 1.0, alpha 0.5, width 3"
    expect_ring(student, w, phi, 5, 1.0, 0.5, 3.0, call=call)
    expect_equal(
        student.last_mutated,
        [],
        call=call,
        hint="build the result as a new array (weights + ...), do not use weights += ... on the argument",
    )


# ---------------------------------------------------------------- q6 learning (see rlcourse.navigation.check)


_INPUTS_HINT = (
    "if q1-q5 pass, check that your functions also work on the experiment's inputs (float32 views, "
    "45 x 200 responses, width 0 for the ablation)"
)


def _experiment(wired, conditions, call, into=None) -> dict:
    """:func:`learning_check` of ``conditions`` with the student's pieces over the wire; the arena, the learning and
    the verdict run here, only the four functions in the student's process."""
    try:
        return learning_check(**wired, conditions=conditions, into=into)
    except (ValueError, FloatingPointError, OverflowError, ZeroDivisionError) as err:
        expect(
            False,
            f"the experiment could not go on with your functions' values ({type(err).__name__}: {str(err):.120})",
            call=call,
            hint=_INPUTS_HINT,
        )


@check("q6", "your pieces learn to navigate, faster with the ring than without it")
def learns(student):
    call = (
        f"run_experiment with your {', '.join(Q6_FUNCTIONS)}; seeds {list(LEARNING_SEEDS)}, 20 trials of at most "
        f"{MAX_TRIAL_STEPS} steps, with ring (width {LEARNING_CONFIG.width:g}) and without (width 0)"
    )
    wired = wired_functions(student)
    got = _experiment(wired, ("ring",), call)
    ok_fall, _, summary = verdict(got)
    few_cells = min(got["n_cells"]["ring"]) < LEARNING_CONFIG.min_active
    expect(
        ok_fall,
        f"the latency did not fall enough: {summary} (the runs without the ring are not needed then); "
        f"needed: median over seeds of mean latency of trials 1-{EARLY} / mean of the last {LATE} >= {FACTOR:g}",
        call=call,
        hint="almost no view cell was recruited: should_recruit must say True while there are no cells yet (q4)"
        if few_cells
        else _INPUTS_HINT,
    )
    _, ok_ring, summary = verdict(_experiment(wired, ("no_ring",), call, into=got))
    expect(
        ok_ring,
        f"ring generalisation did not learn faster than without it: {summary}; needed: {RING_RULE}",
        call=call,
        hint="the ring's factor G must spread each step to the neighbours of the chosen action (q5)",
    )
