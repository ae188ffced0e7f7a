"""Panoramic camera (ray casting) and Gabor bank of lecture example 2."""

import numpy as np
import pytest

from rlcourse.navigation import camera as nc
from rlcourse.navigation import gabor as ng
from rlcourse.navigation.arena import load_layout


def test_ray_distances_in_the_box():
    layout = load_layout("empty")
    angles = np.array([0.0, np.pi / 2, np.pi, 3 * np.pi / 2, np.pi / 4])
    index, distance, along = nc.cast_rays(layout.segments, np.array([20.0, 15.0]), angles)
    np.testing.assert_allclose(distance[:4], [60.0, 45.0, 20.0, 15.0])
    assert list(index[:4]) == [1, 2, 3, 0]  # east, north, west, south walls
    np.testing.assert_allclose(along[:2], [15.0, 60.0])  # north wall runs from (80, 60) to (0, 60)
    np.testing.assert_allclose(distance[4], 45 * np.sqrt(2))  # reaches the north wall at x = 65


def test_view_shows_wall_patterns_and_distance_as_height():
    layout = load_layout("empty")
    camera = nc.Camera()
    image = nc.panoramic_view(layout, np.array([10.0, 30.0]), 0.0, camera)  # near the west wall
    assert image.shape == (camera.height, camera.width) and image.dtype == np.float32
    column_of = lambda world: int(np.argmin(np.abs(np.angle(np.exp(1j * (camera.azimuths(0.0) - world))))))
    east, west = image[:, column_of(0.0)], image[:, column_of(np.pi)]
    wall_rows = lambda col: np.count_nonzero((col != nc.SKY) & (col != nc.FLOOR))
    assert wall_rows(west) > 3 * wall_rows(east)  # 10 cm away looks taller than 70 cm away
    assert image[camera.height // 2, column_of(np.pi / 2)] == pytest.approx(0.85)  # north wall grey
    assert image[0].max() == pytest.approx(nc.SKY) and image[-1].min() == pytest.approx(nc.FLOOR)


def test_turning_shifts_the_360_panorama_circularly():
    layout = load_layout("obstacle")
    camera = nc.Camera()
    base = nc.panoramic_view(layout, np.array([20.0, 20.0]), 0.0, camera)
    turned = nc.panoramic_view(layout, np.array([20.0, 20.0]), np.deg2rad(24), camera)
    np.testing.assert_allclose(np.roll(turned, -24, axis=1), base)


@pytest.mark.parametrize("fov", [240.0, 280.0, 360.0])
def test_configurable_field_of_view(fov):
    camera = nc.Camera(fov_deg=fov, width=120)
    az = camera.azimuths(0.0)
    assert np.rad2deg(az[0] - az[-1] + camera.column_step) == pytest.approx(fov)
    assert nc.panoramic_view(load_layout("office"), np.array([15.0, 50.0]), 1.0, camera).shape == (32, 120)


def test_gabor_kernel_formula():
    g = ng.gabor_kernel(9, wavelength=4.0, orientation=0.0, sigma=2.0)
    assert g.shape == (9, 9) and np.iscomplexobj(g)
    assert g[4, 4] == pytest.approx(1 / (2 * np.pi * 4.0))  # centre: envelope peak, phase 0
    assert g[4, 5] == pytest.approx(np.exp(-1 / 8) / (8 * np.pi) * 1j)  # one column right: quarter period
    rotated = ng.gabor_kernel(9, 4.0, np.pi / 2, 2.0)
    np.testing.assert_allclose(rotated, g.T)  # θ = 90°: the carrier runs along rows


def test_gabor_amplitude_of_a_matched_grating():
    size, wavelength = 15, 5.0
    g = ng.gabor_kernel(size, wavelength, 0.0, 3.0)
    cols = np.arange(60)
    image = np.tile(np.cos(2 * np.pi * cols / wavelength), (20, 1))
    amp = ng.gabor_amplitudes(
        image,
        np.stack([g, ng.gabor_kernel(size, wavelength, np.pi / 2, 3.0)]),
        np.array([[10, 20], [10, 22], [10, 31]]),
    )
    assert amp.shape == (3, 2)
    np.testing.assert_allclose(amp[:, 0], amp[0, 0], rtol=5e-3)  # amplitude ignores the phase
    assert amp[0, 0] > 20 * amp[0, 1]  # orthogonal orientation barely responds
    # a real filter would see the phase; the amplitude is |cos-part + i sin-part|
    real_part = np.abs(np.real(image[3:18, 13:28].ravel() @ g.ravel()))
    assert real_part == pytest.approx(amp[0, 0], rel=1e-3)  # at phase 0 all energy is in the cosine
    real_shifted = np.abs(np.real(image[3:18, 14:29].ravel() @ g.ravel()))  # one column on: the cosine part drops
    assert real_shifted < 0.5 * amp[1, 0]


def test_default_bank_is_lecture_sized_and_one_product_matches_reference():
    bank = ng.default_bank()
    assert len(bank.locations) == 45 and bank.n_responses == 9000
    image = nc.panoramic_view(load_layout("office"), np.array([15.0, 50.0]), 1.0)
    fast = bank.responses(image)
    assert fast.shape == (45, 200)
    np.testing.assert_allclose(fast, ng.gabor_amplitudes(image, bank.kernels, bank.locations), rtol=1e-4, atol=1e-6)


def test_columns_wrap_around_the_panorama():
    g = ng.gabor_kernel(7, 3.0, 0.3, 1.5)
    rng = np.random.default_rng(0)
    image = rng.random((16, 40))
    wrapped = ng.gabor_amplitudes(image, g, np.array([[8, 1]]))
    shifted = ng.gabor_amplitudes(np.roll(image, 10, axis=1), g, np.array([[8, 11]]))
    np.testing.assert_allclose(wrapped, shifted)
