"""Geometry: rot6d, contact frame, cloud normalisation and the door frame from the bounding box."""

import numpy as np
import pytest
import torch
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gym_door import rotations as np_rotations
from lerobot_objectcentric.geometry import (
    CLOUD_CENTERS,
    MIN_DOOR_HEIGHT,
    clamp_to_centre_bounds,
    cloud_centers,
    cut_extents,
    door_heights,
    door_rotation_from_points,
    door_rotations,
    from_cloud_frame,
    height_factors,
    masked_extents,
    matrix_to_rot6d,
    normalize_cloud,
    pose_from_contact_frame,
    pose_to_contact_frame,
    rot6d_to_matrix,
    scale_to_height,
    to_cloud_frame,
)
from lerobot_objectcentric.pointcloud import resample_points

SEEDS = st.integers(0, 2**32 - 1)
ANGLES = st.floats(-np.pi, np.pi, allow_nan=False)


def random_rotations(generator: torch.Generator, *shape: int) -> torch.Tensor:
    """Uniform random rotations (*shape, 3, 3), float64, from QR of Gaussian matrices."""
    q, r = torch.linalg.qr(torch.randn(*shape, 3, 3, generator=generator, dtype=torch.float64))
    q = q * torch.sign(torch.diagonal(r, dim1=-2, dim2=-1)).unsqueeze(-2)
    return q * torch.det(q)[..., None, None]  # flip to det +1


def random_poses(generator: torch.Generator, *shape: int) -> torch.Tensor:
    position = torch.randn(*shape, 3, generator=generator, dtype=torch.float64)
    rot6d = matrix_to_rot6d(random_rotations(generator, *shape))
    width = torch.rand(*shape, 1, generator=generator, dtype=torch.float64) * 0.085
    return torch.cat([position, rot6d, width], dim=-1)


def yaw(angle: float) -> np.ndarray:
    return np_rotations.rotation_about_z(angle)


def angle_between_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0))))


# --- rot6d -------------------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(seed=SEEDS)
def test_rot6d_round_trip_and_orthonormality(seed):
    generator = torch.Generator().manual_seed(seed)
    rotation = random_rotations(generator, 8)
    back = rot6d_to_matrix(matrix_to_rot6d(rotation))
    torch.testing.assert_close(back, rotation)

    matrix = rot6d_to_matrix(torch.randn(8, 6, generator=generator, dtype=torch.float64))
    torch.testing.assert_close(
        matrix.transpose(-1, -2) @ matrix, torch.eye(3, dtype=torch.float64).expand(8, 3, 3)
    )
    torch.testing.assert_close(torch.det(matrix), torch.ones(8, dtype=torch.float64))


@settings(max_examples=50, deadline=None)
@given(seed=SEEDS)
def test_rot6d_agrees_with_gym_door_numpy(seed):
    generator = torch.Generator().manual_seed(seed)
    rotation = random_rotations(generator, 4)
    raw = torch.randn(4, 6, generator=generator, dtype=torch.float64)
    np.testing.assert_allclose(
        matrix_to_rot6d(rotation).numpy(), np_rotations.matrix_to_rot6d(rotation.numpy())
    )
    np.testing.assert_allclose(
        rot6d_to_matrix(raw).numpy(), np_rotations.rot6d_to_matrix(raw.numpy()), atol=1e-12
    )


def test_rot6d_rejects_wrong_shapes():
    with pytest.raises(ValueError, match=r"\(\.\.\., 3, 3\)"):
        matrix_to_rot6d(torch.zeros(4, 3))
    with pytest.raises(ValueError, match=r"\(\.\.\., 6\)"):
        rot6d_to_matrix(torch.zeros(4, 9))


# --- contact frame -----------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(seed=SEEDS, chunk=st.sampled_from([None, 1, 7]))
def test_contact_frame_round_trip(seed, chunk):
    generator = torch.Generator().manual_seed(seed)
    shape = (5,) if chunk is None else (5, chunk)
    pose = random_poses(generator, *shape)
    rotation = random_rotations(generator, 5)
    contact = torch.randn(5, 3, generator=generator, dtype=torch.float64)
    in_frame = pose_to_contact_frame(pose, rotation, contact)
    assert in_frame.shape == pose.shape
    torch.testing.assert_close(pose_from_contact_frame(in_frame, rotation, contact), pose)
    torch.testing.assert_close(in_frame[..., 9], pose[..., 9])


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS)
def test_contact_frame_identities(seed):
    """The contact point maps to the origin, an end effector aligned with the door to the identity."""
    generator = torch.Generator().manual_seed(seed)
    rotation = random_rotations(generator, 3)  # world-to-door R
    contact = torch.randn(3, 3, generator=generator, dtype=torch.float64)
    door_aligned = matrix_to_rot6d(rotation.transpose(-1, -2))  # R_ee = R_door
    pose = torch.cat([contact, door_aligned, torch.full((3, 1), 0.04, dtype=torch.float64)], dim=-1)
    in_frame = pose_to_contact_frame(pose, rotation, contact)
    torch.testing.assert_close(in_frame[:, :3], torch.zeros(3, 3, dtype=torch.float64))
    torch.testing.assert_close(
        rot6d_to_matrix(in_frame[:, 3:9]), torch.eye(3, dtype=torch.float64).expand(3, 3, 3)
    )


def test_contact_frame_re_orthonormalises():
    pose = torch.tensor([[0.1, 0.2, 0.3, 2.0, 0.0, 0.0, 0.5, 3.0, 0.0, 0.02]])
    out = pose_to_contact_frame(pose, torch.eye(3).unsqueeze(0), torch.zeros(1, 3))
    torch.testing.assert_close(out[0, 3:9], torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]))


def test_contact_frame_rejects_wrong_shapes():
    rotation, contact = torch.eye(3).expand(2, 3, 3), torch.zeros(2, 3)
    with pytest.raises(ValueError, match="pose must be"):
        pose_to_contact_frame(torch.zeros(2, 9), rotation, contact)
    with pytest.raises(ValueError, match="pose must be"):
        pose_from_contact_frame(torch.zeros(10), rotation, contact)
    with pytest.raises(ValueError, match="rotation must be"):
        pose_to_contact_frame(torch.zeros(2, 4, 10), torch.eye(3).expand(3, 3, 3), contact)
    with pytest.raises(ValueError, match="contact_point must be"):
        pose_from_contact_frame(torch.zeros(2, 10), rotation, torch.zeros(2, 1, 3))


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS)
def test_normalize_cloud_centres_and_aligns(seed):
    generator = torch.Generator().manual_seed(seed)
    points = torch.randn(2, 50, 3, generator=generator, dtype=torch.float64)
    rotation = random_rotations(generator, 2)
    normalised = normalize_cloud(points, rotation, "centroid")
    torch.testing.assert_close(normalised.mean(dim=1), torch.zeros(2, 3, dtype=torch.float64))
    centred = points - points.mean(dim=1, keepdim=True)
    torch.testing.assert_close(normalised[:, 0], (rotation @ centred[:, 0].unsqueeze(-1)).squeeze(-1))
    boxed = normalize_cloud(points, rotation, "box")
    torch.testing.assert_close(boxed.amax(dim=1), -boxed.amin(dim=1))  # the box's centre at the origin
    torch.testing.assert_close(boxed - boxed[:, :1], normalised - normalised[:, :1])  # the same shape
    with pytest.raises(ValueError, match="points must be"):
        normalize_cloud(points[0], rotation, "box")
    with pytest.raises(ValueError, match="rotation must be"):
        normalize_cloud(points, rotation[:1], "box")
    with pytest.raises(ValueError, match="center must be one of"):
        normalize_cloud(points, rotation, "median")


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS, center=st.sampled_from(CLOUD_CENTERS))
def test_normalized_cloud_is_that_of_the_door_wherever_it_stands(seed, center):
    """Moving the door and its frame together (P Q^T + t, R Q^T) leaves the normalised cloud as it was."""
    generator = torch.Generator().manual_seed(seed)
    points = torch.randn(2, 40, 3, generator=generator, dtype=torch.float64)
    rotation, motion = random_rotations(generator, 2), random_rotations(generator, 2)
    shift = torch.randn(2, 1, 3, generator=generator, dtype=torch.float64)
    moved = points @ motion.transpose(-1, -2) + shift
    torch.testing.assert_close(
        normalize_cloud(moved, rotation @ motion.transpose(-1, -2), center),
        normalize_cloud(points, rotation, center),
    )
    torch.testing.assert_close(
        cloud_centers(moved, rotation @ motion.transpose(-1, -2), center),
        (cloud_centers(points, rotation, center).unsqueeze(1) @ motion.transpose(-1, -2) + shift).squeeze(1),
    )


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS, center=st.sampled_from(CLOUD_CENTERS), anchor=st.integers(0, 39))
def test_points_move_into_and_out_of_the_cloud_frame(seed, center, anchor):
    """Any point of the cloud serves as the anchor; the cloud itself maps onto its normalised copy."""
    generator = torch.Generator().manual_seed(seed)
    points = torch.randn(2, 40, 3, generator=generator, dtype=torch.float64)
    rotation = random_rotations(generator, 2)
    normalized = normalize_cloud(points, rotation, center)
    a, a_normalized = points[:, anchor : anchor + 1], normalized[:, anchor : anchor + 1]
    torch.testing.assert_close(to_cloud_frame(points, a, a_normalized, rotation), normalized)
    torch.testing.assert_close(to_cloud_frame(points, points, normalized, rotation), normalized)
    x = torch.randn(2, 5, 3, generator=generator, dtype=torch.float64)
    moved = to_cloud_frame(x, a, a_normalized, rotation)
    torch.testing.assert_close(from_cloud_frame(moved, a, a_normalized, rotation), x)
    torch.testing.assert_close(from_cloud_frame(normalized, a, a_normalized, rotation), points)


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS, copies=st.integers(5, 30))
def test_box_centre_does_not_follow_the_sampling_density(seed, copies):
    """More points on one part of the door (a camera closer to it) move the centroid, not the box's centre."""
    generator = torch.Generator().manual_seed(seed)
    points = torch.randn(1, 40, 3, generator=generator, dtype=torch.float64)
    rotation = random_rotations(generator, 1)
    denser = torch.cat([points, points[:, 3:4].expand(1, copies, 3)], dim=1)
    torch.testing.assert_close(cloud_centers(denser, rotation, "box"), cloud_centers(points, rotation, "box"))
    moved = (cloud_centers(denser, rotation, "centroid") - cloud_centers(points, rotation, "centroid")).norm()
    assert moved > 1e-3 or (points[0, 3] - points[0].mean(dim=0)).norm() < 1e-2


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS, scale=st.floats(0.2, 5.0), height=st.floats(0.3, 2.0))
def test_scale_to_height_sets_the_height_and_forgets_the_size(seed, scale, height):
    generator = torch.Generator().manual_seed(seed)
    door = normalize_cloud(
        torch.randn(3, 40, 3, generator=generator, dtype=torch.float64),
        torch.eye(3).expand(3, 3, 3).double(),
        "centroid",
    )
    scaled = scale_to_height(door, height)
    torch.testing.assert_close(door_heights(scaled), torch.full((3,), height, dtype=torch.float64))
    torch.testing.assert_close(scale_to_height(scale * door, height), scaled)  # the same door at any size
    torch.testing.assert_close(
        scaled.mean(dim=1), torch.zeros(3, 3, dtype=torch.float64)
    )  # about its centroid


def test_door_height_is_the_extent_along_the_hinge():
    corners = torch.tensor([[[x, y, z] for x in (0.0, 0.02) for y in (0.0, 0.45) for z in (-0.4, 0.4)]])
    torch.testing.assert_close(door_heights(corners), torch.tensor([0.8]))


def test_scale_to_height_leaves_a_flat_or_empty_cloud_alone():
    flat = torch.rand(2, 30, 3) * torch.tensor([1.0, 1.0, 0.5 * MIN_DOOR_HEIGHT])
    torch.testing.assert_close(scale_to_height(flat, 0.8), flat, rtol=0, atol=0)
    empty = torch.zeros(1, 30, 3)
    torch.testing.assert_close(scale_to_height(empty, 0.8), empty, rtol=0, atol=0)
    with pytest.raises(ValueError, match="normalized must be"):
        door_heights(flat[0])


def box_door(scale: float, generator: torch.Generator, num_points: int = 400) -> torch.Tensor:
    """A door panel (1, N, 3) of 0.02 x 0.455 x 0.8 m times `scale` about the origin, aligned with the door axes,
    its eight corners included (so its extents are exact)."""
    size = torch.tensor([0.02, 0.455, 0.8], dtype=torch.float64) * scale
    corners = torch.tensor([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    inside = torch.rand(num_points - 8, 3, generator=generator, dtype=torch.float64) - 0.5
    return (torch.cat([corners.double(), inside]) * size)[None]


@settings(max_examples=40, deadline=None)
@given(
    seed=SEEDS,
    scale=st.floats(0.5, 2.0),
    cut=st.floats(0.0, 0.6),
    axis=st.sampled_from([1, 2]),
    top=st.booleans(),
)
def test_a_door_cut_at_the_image_edge_keeps_its_size_and_its_centre_within_the_cut(
    seed, scale, cut, axis, top
):
    """A door cut along one axis (its top or bottom, or one side, outside the image) is sized by the other
    extent: the factors bring it to the training size exactly, and its own centre (the origin) lies within
    `cut_extents` of the cut cloud's box centre along every axis; a whole door has nothing cut."""
    door = box_door(scale, torch.Generator().manual_seed(seed))
    height, width = 0.8, 0.455
    whole = height_factors(door, height, width)
    torch.testing.assert_close(whole, torch.tensor([1 / scale], dtype=torch.float64))
    torch.testing.assert_close(
        cut_extents(door, whole, height, width), torch.zeros(1, 3, dtype=torch.float64)
    )
    extent = door[0, :, axis].amax() - door[0, :, axis].amin()
    sign = 1.0 if top else -1.0
    kept = door[:, sign * door[0, :, axis] <= extent / 2 - cut * extent]
    middle = (kept.amax(dim=1) + kept.amin(dim=1)) / 2
    factors = height_factors(kept - middle, height, width)
    torch.testing.assert_close(factors, whole)
    missing = cut_extents(kept - middle, factors, height, width)
    expected = torch.zeros(1, 3, dtype=torch.float64)
    expected[0, axis] = (extent - (kept[0, :, axis].amax() - kept[0, :, axis].amin())) * factors[0] / 2
    torch.testing.assert_close(missing, expected)
    assert ((middle.abs() * factors) <= missing + 1e-9).all()  # the door's centre within the cut of the box's


def test_height_factors_without_a_width_are_those_of_the_height_alone():
    door = box_door(1.0, torch.Generator().manual_seed(0))
    cut = door[:, door[0, :, 2] <= 0.2]
    assert door_heights(cut) < 0.61
    torch.testing.assert_close(height_factors(cut, 0.8), 0.8 / door_heights(cut))
    torch.testing.assert_close(height_factors(cut, 0.8, 0.455), torch.tensor([1.0], dtype=torch.float64))
    flat = torch.zeros(1, 30, 3)
    torch.testing.assert_close(height_factors(flat, 0.8, 0.455), torch.ones(1))


# --- where a partly seen handle can have its middle ----------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(
    centre=st.floats(-1.0, 1.0),
    half=st.floats(0.01, 0.2),
    ends=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)),
    value=st.floats(-2.0, 2.0),
)
def test_clamping_to_the_centre_bounds_of_a_seen_part_never_moves_away_from_the_centre(
    centre, half, ends, value
):
    """Any part [low, high] of a segment (centre, half) leaves its centre feasible, so the clamp keeps the true
    centre and never takes an estimate farther from it; a feasible estimate stays where it is."""
    a, b = sorted(ends)
    low, high = (torch.tensor(centre - half + 2 * half * end, dtype=torch.float64) for end in (a, b))
    clamped = clamp_to_centre_bounds(torch.tensor(value, dtype=torch.float64), low, high, half)
    exact = clamp_to_centre_bounds(torch.tensor(centre, dtype=torch.float64), low, high, half)
    assert exact.item() == pytest.approx(centre, abs=1e-9)
    assert abs(clamped.item() - centre) <= abs(value - centre) + 1e-9
    assert high - half - 1e-9 <= clamped <= low + half + 1e-9
    if high - half <= value <= low + half:
        assert clamped.item() == value


@given(
    low=st.floats(-1.0, 1.0), length=st.floats(0.0, 0.5), half=st.floats(0.0, 0.5), value=st.floats(-2.0, 2.0)
)
def test_a_part_seen_whole_or_longer_pins_the_centre_between_its_bounds(low, length, half, value):
    """Seen end to end (length = 2 half), the part gives its middle whatever the estimate; seen longer than
    the segment (a stray point), the result lies between the two bounds, which then swap."""
    low_t, high_t = torch.tensor(low, dtype=torch.float64), torch.tensor(low + length, dtype=torch.float64)
    clamped = clamp_to_centre_bounds(torch.tensor(value, dtype=torch.float64), low_t, high_t, length / 2)
    assert clamped.item() == pytest.approx(low + length / 2, abs=1e-9)
    if 2 * half <= length:
        clamped = clamp_to_centre_bounds(torch.tensor(value, dtype=torch.float64), low_t, high_t, half)
        assert low + half - 1e-9 <= clamped.item() <= low + length - half + 1e-9


def test_masked_extents_are_those_of_the_chosen_points_and_infinite_for_none():
    points = torch.randn(3, 50, 3, generator=torch.Generator().manual_seed(0))
    mask = torch.rand(3, 50, generator=torch.Generator().manual_seed(1)) < 0.3
    mask[2] = False
    low, high = masked_extents(points, mask)
    for b in range(2):
        torch.testing.assert_close(low[b], points[b, mask[b]].amin(dim=0))
        torch.testing.assert_close(high[b], points[b, mask[b]].amax(dim=0))
    assert (low[2] == torch.inf).all() and (high[2] == -torch.inf).all()
    with pytest.raises(ValueError, match=r"mask \(B, N\)"):
        masked_extents(points, mask[:, :10])


# --- door frame --------------------------------------------------------------------------------------


def sample_box_surface(rng, low, high, density, faces=None):
    """Uniform points on the faces of an axis-aligned box; `faces` = {(axis, 0 | 1)} or None for all six."""
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    points = []
    for axis in range(3):
        for side in (0, 1):
            if faces is not None and (axis, side) not in faces:
                continue
            others = [a for a in range(3) if a != axis]
            area = np.prod(high[others] - low[others])
            face = rng.uniform(low, high, size=(max(1, int(area * density)), 3))
            face[:, axis] = high[axis] if side else low[axis]
            points.append(face)
    return np.concatenate(points)


def synthetic_door(rng, view: str) -> np.ndarray:
    """Door cloud in its own frame (X = handle-side normal, Y along the width, Z up), hinge on x = y = 0.

    Panel 0.3-0.6 (width) x 0.6-1.0 (height) x 0.02-0.04 (thickness), handle bar centred 8 cm in front of
    the face near the free edge. `view`: "all" faces, "front" face only, "oblique" (front face and the
    free edge), or "occluded" (front face with a vertical band of the panel missing).
    """
    width, height, thick = rng.uniform(0.3, 0.6), rng.uniform(0.6, 1.0), rng.uniform(0.02, 0.04)
    density = 8000.0
    faces = None if view == "all" else {(0, 1)} | ({(1, 1)} if view == "oblique" else set())
    panel = sample_box_surface(rng, [-thick / 2, 0.0, 0.0], [thick / 2, width, height], density, faces)
    if view == "occluded":
        start = rng.uniform(0.0, width - 0.25)
        panel = panel[(panel[:, 1] < start) | (panel[:, 1] > start + 0.1)]
    face, bar_y, bar_z, bar_x = thick / 2, width - 0.08, rng.uniform(0.35, 0.55) * height, thick / 2 + 0.08
    bar = sample_box_surface(
        rng,
        [bar_x - 0.012, bar_y - 0.06, bar_z - 0.012],
        [bar_x + 0.012, bar_y + 0.06, bar_z + 0.012],
        density,
    )
    posts = [
        sample_box_surface(rng, [face, y - 0.008, bar_z - 0.008], [bar_x, y + 0.008, bar_z + 0.008], density)
        for y in (bar_y - 0.05, bar_y + 0.05)
    ]
    return np.concatenate([panel, bar, *posts])


@settings(max_examples=60, deadline=None)
@given(
    seed=SEEDS,
    angle=ANGLES,
    offset=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
    view=st.sampled_from(["all", "front", "oblique", "occluded"]),
)
def test_door_frame_matches_true_axes(seed, angle, offset, view):
    rng = np.random.default_rng(seed)
    true_door = yaw(angle)  # the synthetic door's own axes are the identity
    cloud = synthetic_door(rng, view) @ true_door.T + np.asarray(offset)
    cloud = resample_points(cloud, 1024) + rng.normal(0.0, 5e-4, size=(1024, 3))  # ~depth noise
    estimate = door_rotation_from_points(cloud)
    assert np.linalg.det(estimate) == pytest.approx(1.0)
    np.testing.assert_allclose(estimate.T @ estimate, np.eye(3), atol=1e-12)
    assert angle_between_deg(estimate, true_door) < 2.0


@settings(max_examples=60, deadline=None)
@given(
    seed=SEEDS,
    angle=ANGLES,
    offset=st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    view=st.sampled_from(["all", "front"]),
)
def test_door_frame_is_equivariant_under_motions_about_vertical(seed, angle, offset, view):
    rng = np.random.default_rng(seed)
    cloud = synthetic_door(rng, view) @ yaw(rng.uniform(-np.pi, np.pi)).T
    motion = yaw(angle)
    moved = door_rotation_from_points(cloud @ motion.T + np.asarray(offset))
    np.testing.assert_allclose(moved, motion @ door_rotation_from_points(cloud), atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(
    seed=SEEDS,
    x=st.floats(0.45, 0.65),
    y=st.floats(-0.3, 0.3),
    yaw_deg=st.floats(-30.0, 30.0),
    view=st.sampled_from(["all", "front", "oblique"]),
)
@example(seed=2, x=0.5, y=0.0, yaw_deg=0.0, view="oblique")  # a 3.6 cm panel with its free edge in view
def test_door_frame_with_the_handle_hidden_faces_the_robot(seed, x, y, yaw_deg, view):
    """The arm can hide the whole handle; the panel alone then signs X towards the robot at the origin,
    which in every placement of the knob ranges is the handle's side."""
    rng = np.random.default_rng(seed)
    door = synthetic_door(rng, view)
    panel = door[door[:, 0] <= 0.021]  # the handle starts at the face, at most 2 cm in front of the centre
    true_door = yaw(np.pi + np.deg2rad(yaw_deg))  # X, out of the handle face, points back at the robot
    cloud = (panel - panel.mean(axis=0)) @ true_door.T + np.array([x, y, 0.45])
    cloud = resample_points(cloud, 1024) + rng.normal(0.0, 5e-4, size=(1024, 3))
    assert angle_between_deg(door_rotation_from_points(cloud), true_door) < 2.0


def test_door_frame_of_a_flat_panel_without_thickness():
    """A zero-thickness front face (footprint = a segment) still gives its normal, handle side positive."""
    rng = np.random.default_rng(0)
    panel = np.column_stack([np.zeros(300), rng.uniform(0, 0.5, 300), rng.uniform(0, 0.8, 300)])
    handle = np.column_stack([np.full(12, 0.08), np.linspace(0.35, 0.47, 12), np.full(12, 0.4)])
    np.testing.assert_allclose(
        door_rotation_from_points(np.concatenate([panel, handle])), np.eye(3), atol=1e-9
    )


def test_door_rotations_batches_world_to_door():
    rng = np.random.default_rng(1)
    angles = [0.3, -2.0]
    clouds = [resample_points(synthetic_door(rng, "front") @ yaw(a).T, 512) for a in angles]
    batch = torch.from_numpy(np.stack(clouds)).float()
    rotations = door_rotations(batch)
    assert rotations.dtype == torch.float32 and rotations.shape == (2, 3, 3)
    for rotation, angle in zip(rotations, angles, strict=True):
        np.testing.assert_allclose(rotation.numpy(), yaw(angle).T, atol=1e-4)
    with pytest.raises(ValueError, match=r"\(B, N, 3\)"):
        door_rotations(batch[0])
    with pytest.raises(ValueError, match="empty batch"):
        door_rotations(batch[:0])


@pytest.mark.parametrize(
    ("points", "match"),
    [
        (np.zeros((0, 3)), "empty"),
        (np.random.default_rng(0).random((5, 3)), "at least 10"),
        (np.zeros((20, 2)), r"\(N, 3\)"),
        (np.zeros((4, 20, 3)), r"\(N, 3\)"),
        (
            np.where(np.arange(60).reshape(20, 3) == 7, np.nan, 1.0 * np.arange(60).reshape(20, 3)),
            "NaN or inf",
        ),
        (
            np.where(np.arange(60).reshape(20, 3) == 7, np.inf, 1.0 * np.arange(60).reshape(20, 3)),
            "NaN or inf",
        ),
        (np.outer(np.linspace(0, 1, 50), [0.3, -0.2, 0.9]) + 1.0, "collinear"),
        (np.ones((30, 3)), "collinear or all points coincide"),
    ],
    ids=["empty", "too_few", "two_columns", "batched", "nan", "inf", "collinear", "coincident"],
)
def test_door_frame_rejects_bad_clouds(points, match):
    with pytest.raises(ValueError, match=match):
        door_rotation_from_points(points)
