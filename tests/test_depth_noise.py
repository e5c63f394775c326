"""The RealSense D435 depth noise model: its statistics match its stated parameters (gym_door.depth_noise)."""

import numpy as np
import pytest

from gym_door.depth_noise import REALSENSE_D435, get_depth_noise
from gym_door.sensing import Intrinsics

MODEL = REALSENSE_D435


def _intrinsics(size: int, focal: float) -> Intrinsics:
    return Intrinsics(focal, focal, size / 2 - 0.5, size / 2 - 0.5)


def _plane_depth(size: int, focal: float, distance: float, tilt_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Depth of a plane through (0, 0, distance) turned by tilt about the camera's x axis (0 where the ray
    misses it), and the exact incidence angle [deg] of each pixel's ray on it."""
    k = _intrinsics(size, focal)
    rows, cols = np.indices((size, size), dtype=np.float64)
    rays = np.stack([(cols - k.cx) / k.fx, (rows - k.cy) / k.fy, np.ones_like(rows)], axis=-1)
    normal = np.array([0.0, np.sin(np.deg2rad(tilt_deg)), -np.cos(np.deg2rad(tilt_deg))])
    t = (normal @ [0.0, 0.0, distance]) / (rays @ normal)
    t = np.where((t > 0) & (t < 20.0), t, 0.0)
    cosine = np.abs(rays @ normal) / np.linalg.norm(rays, axis=-1)
    return t, np.rad2deg(np.arccos(cosine))


def test_sigma_follows_the_stereo_formula_and_the_datasheet_bound():
    # z^2 * 0.08 px / (424 px * 0.05 m): 3.8 mm at 1 m; <= 2% at 2 m (the D400 data sheet's RMS spec).
    assert MODEL.native_focal_px == pytest.approx(424.0)
    assert MODEL.sigma(np.array(1.0)) == pytest.approx(0.08 / (424 * 0.05))
    assert MODEL.sigma(np.array(2.0)) / 2.0 <= 0.02
    assert MODEL.sigma(np.array(2.0)) == pytest.approx(4 * MODEL.sigma(np.array(1.0)))


@pytest.mark.parametrize("distance", [0.5, 1.0, 1.5, 2.5])
def test_error_std_grows_with_depth_as_stated(distance):
    depth = np.full((160, 160), distance)
    noisy = MODEL.apply(depth, _intrinsics(160, 100.0), np.random.default_rng(0))
    valid = noisy > 0
    error = noisy[valid] - distance
    expected = np.sqrt(MODEL.sigma(np.array(distance)) ** 2 + MODEL.depth_unit**2 / 12)
    assert np.std(error) == pytest.approx(expected, rel=0.05)
    assert abs(np.mean(error)) < 4 * expected / np.sqrt(valid.sum()) + 1e-4
    np.testing.assert_allclose(noisy / MODEL.depth_unit, np.rint(noisy / MODEL.depth_unit), atol=1e-3)


def test_left_border_and_occlusion_bands_have_the_stereo_widths():
    focal, far, near = 200.0, 2.0, 1.0
    depth = np.full((20, 100), far)
    depth[:, 60:] = near  # a near object right of column 60 over a far wall
    occluded = MODEL.occluded(depth, _intrinsics(100, focal))
    border = focal * MODEL.baseline / far  # 5 px of the left image edge
    shadow = focal * MODEL.baseline * (1 / near - 1 / far)  # 5 px left of the near object's edge
    columns = np.flatnonzero(occluded[0])
    assert np.all(occluded == occluded[0])  # the same in every row
    expected = {u for u in range(100) if u < border - 0.5 or 60 - shadow <= u < 60}
    assert set(columns.tolist()) == expected


def test_edge_holes_have_the_stated_probability():
    focal = 100.0
    depth = np.full((400, 400), 1.0)
    depth[:, 200:] = 1.5  # far surface right of the edge: no occlusion band on the near side
    k = _intrinsics(400, focal)
    edges = MODEL.edges(depth)
    assert set(np.flatnonzero(edges[0]).tolist()) == {199, 200}
    assert not MODEL.edges(np.full((10, 10), 1.0)).any()
    holes = MODEL.apply(depth, k, np.random.default_rng(1)) == 0
    expected = MODEL.edge_band_px * focal / MODEL.native_focal_px  # 2 native px in this image's px
    assert holes[:, 199].mean() == pytest.approx(expected, abs=0.08)  # near side of the edge
    interior = holes[:, 210:390]
    assert interior.mean() < 0.01


@pytest.mark.parametrize("tilt_deg", [40.0, 74.0, 78.0, 83.0, 88.0])
def test_grazing_holes_follow_the_stated_ramp(tilt_deg):
    size, focal = 120, 400.0
    depth, incidence = _plane_depth(size, focal, 3.0, tilt_deg)
    k = _intrinsics(size, focal)
    usable = ~MODEL.occluded(depth, k) & (depth >= MODEL.min_depth) & (depth <= MODEL.max_depth)
    usable[1:-1, 1:-1] &= usable[:-2, 1:-1] & usable[2:, 1:-1]  # the gradient stays on the plane
    assert usable.sum() > 500
    np.testing.assert_allclose(MODEL.incidence_deg(depth, k)[usable], incidence[usable], atol=0.5)
    holes = MODEL.apply(depth, k, np.random.default_rng(2)) == 0
    ramp = (incidence - MODEL.grazing_start_deg) / (MODEL.grazing_end_deg - MODEL.grazing_start_deg)
    expected = np.clip(ramp, 0.0, 1.0)[usable].mean()
    n = usable.sum()
    assert holes[usable].mean() == pytest.approx(
        expected, abs=4 * np.sqrt(expected * (1 - expected) / n) + 0.01
    )


def test_out_of_range_and_background_are_holes():
    depth = np.array([[0.1, 1.0, 50.0]] * 4)
    noisy = MODEL.apply(depth, _intrinsics(3, 1.0), np.random.default_rng(0))
    assert np.all(noisy[:, 0] == 0) and np.all(noisy[:, 2] == 0)


def test_noise_is_deterministic_under_a_seed():
    depth, _ = _plane_depth(64, 80.0, 1.2, 30.0)
    k = _intrinsics(64, 80.0)
    first = MODEL.apply(depth, k, np.random.default_rng(5))
    np.testing.assert_array_equal(first, MODEL.apply(depth, k, np.random.default_rng(5)))
    assert not np.array_equal(first, MODEL.apply(depth, k, np.random.default_rng(6)))
    assert first.dtype == np.float32 and first.shape == depth.shape


def _hole_probability_rule(depth: np.ndarray, k: Intrinsics) -> np.ndarray:
    """The module docstring's hole rules written out plainly (all pairs of columns, 3-D normals): the statement
    that the compiled `hole_probability` must equal."""
    width = depth.shape[1]
    columns = np.arange(width) - k.fx * MODEL.baseline / np.maximum(depth, 1e-6)  # landing in the right image
    right_of = np.triu(np.ones((width, width), dtype=bool), 1)  # [u, u']: u' strictly right of u
    occluded = ((columns[:, None, :] <= columns[:, :, None]) & right_of).any(axis=2) | (columns < -0.5)
    edges = np.zeros(depth.shape, dtype=bool)
    for axis in (0, 1):
        first, second = np.moveaxis(depth, axis, 0)[:-1], np.moveaxis(depth, axis, 0)[1:]
        jump = np.abs(second - first) > MODEL.edge_jump * np.minimum(first, second)
        np.moveaxis(edges, axis, 0)[:-1] |= jump
        np.moveaxis(edges, axis, 0)[1:] |= jump
    rows, cols = np.indices(depth.shape)
    rays = np.stack([(cols - k.cx) / k.fx, (rows - k.cy) / k.fy, np.ones(depth.shape)], -1)
    tangents = []  # dP/du and dP/dv of P = z * ray: z' * ray + z * d(ray)
    for axis, ray_step in ((1, [1.0 / k.fx, 0.0, 0.0]), (0, [0.0, 1.0 / k.fy, 0.0])):
        z = np.moveaxis(depth, axis, 0)
        backward = np.concatenate([z[1:2] - z[:1], z[1:] - z[:-1]])  # the inner neighbour at the borders
        forward = np.concatenate([z[1:] - z[:-1], z[-1:] - z[-2:-1]])
        # One-sided, the smaller depth step (backward on a tie).
        slope = np.moveaxis(np.where(np.abs(forward) <= np.abs(backward), forward, backward), 0, axis)
        tangents.append(slope[..., None] * rays + depth[..., None] * np.array(ray_step))
    normal = np.cross(*tangents)
    cosine = np.abs((normal * rays).sum(-1)) / np.maximum(
        np.linalg.norm(normal, axis=-1) * np.linalg.norm(rays, axis=-1), 1e-300
    )
    incidence = np.rad2deg(np.arccos(np.clip(cosine, 0.0, 1.0)))
    ramp = (incidence - MODEL.grazing_start_deg) / (MODEL.grazing_end_deg - MODEL.grazing_start_deg)
    grazing = np.clip(ramp, 0.0, 1.0)
    edge = np.where(edges, min(1.0, MODEL.edge_band_px * k.fx / MODEL.native_focal_px), 0.0)
    probability = 1.0 - (1.0 - grazing) * (1.0 - edge)
    certain = occluded | (depth < MODEL.min_depth) | (depth > MODEL.max_depth)
    return np.where(certain, 1.0, probability)


@pytest.mark.parametrize("seed", range(4))
def test_noise_equals_its_rules_pixel_by_pixel(seed):
    """The compiled per-pixel model gives what its rules give written out plainly, on boxes before a tilted
    wall (edges, occlusion bands, grazing faces), and `apply` is those holes and the rounded noisy depth from
    its two draws (one uniform, then one normal, per pixel)."""
    rng = np.random.default_rng(seed)
    size, focal = 48, 40.0
    depth, _ = _plane_depth(size, focal, rng.uniform(1.0, 3.0), rng.uniform(0.0, 80.0))
    for _ in range(3):  # near boxes
        v, u = rng.integers(0, size - 8, 2)
        depth[v : v + rng.integers(3, 12), u : u + rng.integers(3, 12)] = rng.uniform(0.1, 1.0)
    k = _intrinsics(size, focal)
    expected = _hole_probability_rule(depth, k)
    probability = MODEL.hole_probability(depth, k)
    np.testing.assert_allclose(probability, expected, rtol=0, atol=1e-9)
    assert 0.05 < (probability > 0).mean() < 0.95
    noisy = MODEL.apply(depth, k, np.random.default_rng(seed))
    draws = np.random.default_rng(seed)
    hole = draws.random(depth.shape) < probability
    value = np.rint((depth + MODEL.sigma(depth) * draws.standard_normal(depth.shape)) / MODEL.depth_unit)
    value *= MODEL.depth_unit
    np.testing.assert_array_equal(noisy, np.where(hole | (value <= 0), 0.0, value).astype(np.float32))


def test_unknown_model_names_the_knob():
    assert get_depth_noise("none") is None
    with pytest.raises(ValueError, match="depth_noise='kinect'"):
        get_depth_noise("kinect")
