"""`cloud_source="crop"`: crop box, robot self-filter, the env's knobs and the `objectcentric_depth_to_cloud` step."""

import itertools
import json

import mujoco
import numpy as np
import pytest
import torch
from hypothesis import example, given, settings
from hypothesis import strategies as st
from lerobot.processor import ProcessorStepRegistry
from scipy.spatial import cKDTree

import lerobot_objectcentric  # noqa: F401  (registers the step)
from gym_door import constants as c
from gym_door import panel_face, scene, sensing
from gym_door import variations as v
from gym_door.env import DoorEnv
from gym_door.expert import DoorExpert
from gym_door.panel_face import points_behind_face
from gym_door.self_filter import DEFAULT_MARGIN, SelfFilter, hull_planes
from lerobot_objectcentric.env_config import DoorEnv as DoorEnvConfig
from lerobot_objectcentric.geometry import door_rotation_from_points
from lerobot_objectcentric.processor_depth_to_cloud import DepthToCloudProcessorStep

MAX_COVERED_ANGLE = np.deg2rad(60.0)  # the default crop box holds the door this far open (expert: 45 deg)


def _geom_corners(model: mujoco.MjModel, data: mujoco.MjData, names: tuple[str, ...]) -> np.ndarray:
    corners = []
    for name in names:
        g = model.geom(name).id
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        for signs in itertools.product((-1.0, 1.0), repeat=3):
            corners.append(
                data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3) @ (centre + half * np.array(signs))
            )
    return np.array(corners)


@pytest.mark.parametrize("door_scale", v.DOOR_SCALE_RANGE)
def test_default_crop_box_holds_the_door_at_the_knob_extremes(door_scale):
    """Panel and handle (their bounding boxes) at every corner of the placement ranges plus their noise, both
    door sizes, closed to 60 deg open, lie inside the default box with 2 cm to spare; the floor is below it."""
    model = scene.build_scene_model(door_scale, "panda")
    data = mujoco.MjData(model)
    hinge = model.joint(c.HINGE_JOINT).qposadr[0]
    xs = (v.DOOR_X_RANGE[0] - v.XY_NOISE, v.DOOR_X_RANGE[1] + v.XY_NOISE)
    ys = (v.DOOR_Y_RANGE[0] - v.XY_NOISE, v.DOOR_Y_RANGE[1] + v.XY_NOISE)
    yaw_range = (v.DOOR_YAW_DEG_RANGE[0] - v.YAW_NOISE_DEG, v.DOOR_YAW_DEG_RANGE[1] + v.YAW_NOISE_DEG)
    corners = []
    for x, y, yaw in itertools.product(xs, ys, np.deg2rad(np.linspace(*yaw_range, 7))):
        scene.place_door(model, (x, y), yaw)
        for angle in np.linspace(0.0, MAX_COVERED_ANGLE, 5):
            data.qpos[hinge] = angle
            mujoco.mj_kinematics(model, data)
            corners.append(_geom_corners(model, data, c.DOOR_GEOMS))
    corners = np.concatenate(corners)
    assert np.all(corners >= sensing.CROP_BOX_LOW + np.array([0.02, 0.02, 0.0]))
    assert np.all(corners <= sensing.CROP_BOX_HIGH - 0.02)
    assert corners[:, 2].min() >= sensing.CROP_BOX_LOW[2] > 0.0  # the floor (z = 0) is cut


@given(st.lists(st.tuples(*[st.floats(-1.0, 1.0)] * 3), min_size=4, max_size=60, unique=True))
@settings(max_examples=30, deadline=None)
def test_hull_planes_contain_every_vertex_and_nothing_far(points):
    vertices = np.array(points)
    if np.linalg.matrix_rank(vertices - vertices.mean(0)) < 3:
        return  # flat: no 3-D hull
    planes = hull_planes(vertices)
    np.testing.assert_allclose(np.linalg.norm(planes[:, :3], axis=1), 1.0)
    assert (vertices @ planes[:, :3].T + planes[:, 3]).max() <= 1e-9
    far = vertices.mean(0) + 10.0 * np.eye(3)
    assert np.all((far @ planes[:, :3].T + planes[:, 3]).max(axis=1) > 0)


def _surface_samples(model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray, rng) -> np.ndarray:
    """Points on the geoms as placed in `data`: mesh vertices, random points on primitives' surfaces."""
    points = []
    for g in geoms:
        kind, size = model.geom_type[g], model.geom_size[g]
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = model.geom_dataid[g]
            local = model.mesh_vert[
                model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]
            ]
        else:
            direction = rng.normal(size=(200, 3))
            direction /= np.linalg.norm(direction, axis=1, keepdims=True)
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                local = direction / np.abs(direction).max(1, keepdims=True) * size
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                local = direction * size[0] + np.outer(rng.uniform(-1, 1, 200) * size[1], [0, 0, 1])
            elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                radial = direction[:, :2] / np.linalg.norm(direction[:, :2], axis=1, keepdims=True)
                local = np.column_stack([radial * size[0], rng.uniform(-1, 1, 200) * size[1]])
            else:
                local = direction * size[0]
        points.append(data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T)
    return np.concatenate(points)


def _arm_scene(robot: str) -> tuple:
    """The scene's model and data, the arm's self-filter, its drawn collision geoms and its joints."""
    model = scene.build_scene_model(1.0, robot)
    data = mujoco.MjData(model)
    filt = SelfFilter(robot)
    arm_root = model.body(filt.arm.base_body).id
    drawn = np.flatnonzero(
        (model.body_rootid[model.geom_bodyid] == arm_root) & (model.geom_group == c.SENSING_GEOM_GROUP)
    )
    return model, data, filt, drawn, [model.joint(j) for j in filt.arm.joints]


@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_self_filter_removes_every_point_of_the_arm_at_random_joints(robot):
    """Points on every drawn collision geom of the scene's arm (the sensing render's stand-ins included), at
    random joints and gripper openings, are all the robot's; the filter places its own arm-alone model."""
    rng = np.random.default_rng(0)
    model, data, filt, drawn, joints = _arm_scene(robot)
    widths, linkage = filt._widths, filt._linkage
    for _ in range(5):
        q = np.array([rng.uniform(*j.range) for j in joints])
        width = rng.uniform(0.0, c.GRIPPER_MAX_WIDTH)
        data.qpos[[j.qposadr[0] for j in joints]] = q
        for joint, column in zip(_linkage_joint_names(filt), linkage.T, strict=True):
            data.qpos[model.joint(joint).qposadr[0]] = np.interp(width, widths, column)
        mujoco.mj_kinematics(model, data)
        filt.place(np.append(q, width))
        points = _surface_samples(model, data, drawn, rng)
        assert filt.contains(points).all()


@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_self_filter_equals_its_rule_geom_by_geom(robot):
    """`contains`'s vectorised pairs give the rule written geom by geom: a point is the robot's when, for some
    geom, it is inside the geom's inflated bounding sphere and its inflated bounding box (in the geom's frame)
    and at most `margin` outside it (meshes: the largest plane violation), on points scattered around the arm."""
    rng = np.random.default_rng(3)
    model, data, filt, drawn, joints = _arm_scene(robot)
    for _ in range(3):
        q = np.array([rng.uniform(*j.range) for j in joints])
        data.qpos[[j.qposadr[0] for j in joints]] = q
        mujoco.mj_kinematics(model, data)
        filt.place(np.append(q, rng.uniform(0.0, c.GRIPPER_MAX_WIDTH)))
        surface = _surface_samples(model, data, drawn, rng)
        points = surface + rng.normal(0.0, 0.03, surface.shape)
        expected = np.zeros(len(points), dtype=bool)
        for i in range(len(filt.geoms)):
            offset = points - filt._pos[i]
            local = offset @ filt._rot[i]
            near = np.einsum("ij,ij->i", offset, offset) <= filt._radius[i] ** 2
            near &= np.all((local >= filt._box[i, 0]) & (local <= filt._box[i, 1]), axis=1)
            if filt._types[i] == mujoco.mjtGeom.mjGEOM_MESH:
                normals, offsets = filt._planes[i]
                outside = (local @ normals + offsets).max(axis=1)
            else:
                size = np.broadcast_to(filt._size[i], local.shape)
                outside = _primitive_distance_outside(int(filt._types[i]), local, size)
            expected |= near & (outside <= filt.margin)
        assert 0.2 < expected.mean() < 0.9
        np.testing.assert_array_equal(filt.contains(points), expected)


def _primitive_distance_outside(kind: int, local: np.ndarray, size: np.ndarray) -> np.ndarray:
    """The rule's distance [m] outside a primitive geom (<= 0 inside), of points (n, 3) in its frame, with its
    MuJoCo size (n, 3): box, sphere, capsule (a segment of half-length size[1]), cylinder."""
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return np.linalg.norm(np.maximum(np.abs(local) - size, 0.0), axis=1)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.linalg.norm(local, axis=1) - size[:, 0]
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axis = np.zeros_like(local)
        axis[:, 2] = np.clip(local[:, 2], -size[:, 1], size[:, 1])
        return np.linalg.norm(local - axis, axis=1) - size[:, 0]
    assert kind == mujoco.mjtGeom.mjGEOM_CYLINDER
    radial = np.linalg.norm(local[:, :2], axis=1) - size[:, 0]
    axial = np.abs(local[:, 2]) - size[:, 1]
    return np.where((radial > 0) & (axial > 0), np.hypot(radial, axial), np.maximum(radial, axial))


def _linkage_joint_names(filt: SelfFilter) -> list[str]:
    names = [filt.model.joint(j).name for j in range(filt.model.njnt)]
    return [name for name in names if name not in filt.arm.joints]


def test_self_filter_keeps_a_door_clear_of_the_arm():
    """At home the arm is >= 10 cm from the door of variation 1: no point of its panel or handle is claimed."""
    model = scene.build_scene_model(1.0, "panda")
    data = mujoco.MjData(model)
    scene.place_door(model, v.VARIATIONS[1].door_xy, 0.0)
    mujoco.mj_kinematics(model, data)
    filt = SelfFilter("panda")
    filt.place(np.append(filt.arm.home_qpos, c.GRIPPER_MAX_WIDTH))
    door = np.array([model.geom(n).id for n in c.DOOR_GEOMS])
    points = _surface_samples(model, data, door, np.random.default_rng(1))
    assert not filt.contains(points).any()


def _crop_env(**kwargs) -> DoorEnv:
    return DoorEnv(obs_type="clouds", cloud_source="crop", obs_depth=True, obs_joint_positions=True, **kwargs)


@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_crop_cloud_has_no_arm_pixel_and_keeps_the_door(robot):
    """The renderer's segmentation (used here only to judge): no arm pixel in the crop box survives the
    self-filter while the expert reaches and grasps; nearly all door pixels do."""
    env = _crop_env(robot=robot, start_xyz_noise=(0.1, 0.2, 0.08), start_yaw_noise_deg=20.0)
    env.reset(seed=1)
    expert = DoorExpert(env.fps)
    expert.reset(env.privileged_state())
    arm = np.flatnonzero(env.model.body_rootid[env.model.geom_bodyid] == env.model.body(env.arm.base_body).id)
    for t in range(35):
        env.step(expert.act(env.privileged_state()))
        if t % 7 != 6:
            continue
        depth, ids = env._get_renderer().depth_and_geoms(env.data, *env.cloud_size, floor=True)
        intrinsics, pose = env.camera_calibration()
        points = sensing.deproject(depth, intrinsics, pose[:3, 3], pose[:3, :3], mask=ids >= 0)
        geoms = ids[ids >= 0]
        in_box = sensing.in_box(points, env.crop_box_low, env.crop_box_high)
        env.self_filter.place(env.joint_positions())
        robot_claims = env.self_filter.contains(points[in_box])
        is_arm = np.isin(geoms[in_box], arm)
        assert is_arm.sum() > 100
        assert robot_claims[is_arm].all()
        is_door = np.isin(geoms[in_box], env._door_geoms)
        assert robot_claims[is_door].mean() < 0.05
    env.close()


def test_at_or_above_keeps_every_pixel_whose_point_is_at_or_above_the_height():
    """The pixels that `at_or_above` keeps are those whose deprojected point (`deproject`) lies at or above the
    height, and those less than a micrometre below it: random camera poses looking down at a floor and heights
    through it."""
    rng = np.random.default_rng(0)
    intrinsics, split = sensing.mujoco_intrinsics(58.0, 48, 64), 0
    for _ in range(50):
        cam_pos = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(0.5, 2.0)])
        yaw, pitch = rng.uniform(-np.pi, np.pi), rng.uniform(0.2, 1.4)  # the optical axis below the horizon
        axis = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)])
        right = np.cross(axis, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        cam_rot = np.column_stack([right, np.cross(axis, right), axis])  # optical x right, y down, z forward
        depth = rng.uniform(0.2, 4.0, (48, 64))
        depth[rng.random(depth.shape) < 0.1] = 0.0  # holes
        height = rng.uniform(-0.5, 1.0)
        z = sensing.deproject(depth, intrinsics, cam_pos, cam_rot)[:, 2].reshape(depth.shape)
        kept = sensing.at_or_above(depth, intrinsics, cam_pos, cam_rot, height)
        assert kept[z >= height].all() and not kept[z < height - 2 * sensing._HEIGHT_SLACK].any()
        split += 0 < kept.sum() < kept.size
    assert split > 10  # images that the height cuts through


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_points_in_box_are_the_points_in_box_mask(dtype):
    """The crop's compiled first cut keeps what `in_box` keeps, in order and dtype: points on the box's faces
    (on a grid of its corners), NaN coordinates, empty and all-inside clouds."""
    rng = np.random.default_rng(0)
    low, high = np.array([0.1, -0.4, 0.03]), np.array([0.9, 0.35, 1.3])
    for size in (0, 1, 7, 5000):
        points = rng.uniform(-0.5, 1.5, (size, 3))
        rows, axes = np.nonzero(rng.random((size, 3)) < 0.2)  # these coordinates on a face of the box
        points[rows, axes] = np.where(rng.random(len(rows)) < 0.5, low[axes], high[axes])
        points[rng.random((size, 3)) < 0.01] = np.nan
        points = points.astype(dtype)
        for box in ((low, high), (np.full(3, -1.0), np.full(3, 2.0))):
            kept = sensing.points_in_box(points, *box)
            expected = points[sensing.in_box(points, *box)]
            assert kept.dtype == expected.dtype and np.array_equal(kept, expected)


def test_isolated_points_are_the_points_alone_in_their_radius():
    grid = np.stack(np.meshgrid(np.arange(0.0, 0.3, 0.01), np.arange(0.0, 0.3, 0.01), [0.0]), -1).reshape(
        -1, 3
    )
    stray = np.array([[0.0, 0.0, 0.5], [0.15, 0.15, 0.099], [0.5, 0.5, 0.5], [0.5, 0.5, 0.59]])
    alone = sensing.isolated_points(np.concatenate([grid, stray]), 0.1)
    # The grid's points and the point 9.9 cm off it stay, as does a pair of points 9 cm apart; one alone goes.
    assert np.flatnonzero(alone).tolist() == [len(grid)]
    assert not sensing.isolated_points(stray[:1], 0.1).any()  # fewer than 2 points: nothing to judge by
    assert sensing.isolated_points(stray[2:], 0.05).all()


def test_isolated_points_equal_the_all_pairs_rule():
    """The cube shortcut gives what comparing every pair gives, on clouds dense, sparse and in between."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        points = rng.normal(size=(int(rng.integers(2, 300)), 3)) * rng.choice([0.05, 0.3, 1.0, 100.0])
        radius = float(rng.choice([0.02, 0.1, 0.3]))
        squared = np.square(points[:, None] - points[None]).sum(-1)
        np.fill_diagonal(squared, np.inf)
        assert np.array_equal(sensing.isolated_points(points, radius), squared.min(axis=1) >= radius**2)


@pytest.mark.parametrize(("seed", "steps"), [(1, 0), (4, 4)])
def test_crop_cloud_drops_the_noise_strays_and_keeps_the_door(seed, steps):
    """Camera turned 30 deg on the default arc, D435 noise: a floor point above the floor cut (seed 1, first
    frame) and a point off the arm's base past the self-filter (seed 4, expert step 4) lie 40-70 cm from the
    door in the crop cloud without `crop_isolated_radius`; with it neither stays and the door and its frame
    (judged by the renderer's segmentation) lose at most a point."""
    env = _crop_env(depth_noise="realsense_d435", camera_xyz=(0.0206, -0.983, 1.2))
    obs, _ = env.reset(seed=seed)
    expert = DoorExpert(env.fps)
    expert.reset(env.privileged_state())
    for _ in range(steps):
        obs, *_ = env.step(expert.act(env.privileged_state()))
    _, ids = env._get_renderer().depth_and_geoms(env.data, *env.cloud_size, floor=True)
    intrinsics, pose = env.camera_calibration()
    valid = obs["depth"] > 0
    points = sensing.deproject(obs["depth"], intrinsics, pose[:3, 3], pose[:3, :3], mask=valid)
    door_ids = [*env._door_geoms, *(env.model.geom(n).id for n in ("jamb_hinge", "jamb_latch", "header"))]
    on_door = np.isin(ids[valid], door_ids)
    env.self_filter.place(obs["joint_positions"])

    def crop(radius):
        kept = sensing.crop_door_points(
            points,
            env.crop_box_low,
            env.crop_box_high,
            env.self_filter.contains,
            pose[:3, 3],
            isolated_radius=radius,
        )
        rows = {p.tobytes(): i for i, p in enumerate(points)}
        door = on_door[[rows[p.tobytes()] for p in kept]]
        distance, _ = cKDTree(kept[door]).query(kept[~door])
        return door.sum(), distance

    door_before, stray_before = crop(None)
    door_after, stray_after = crop(sensing.ISOLATED_RADIUS)
    assert stray_before.max() > 0.4
    assert len(stray_after) == 0 or stray_after.max() < sensing.ISOLATED_RADIUS
    assert door_before - door_after <= 1
    # The env's own cloud went through the same rule: none of its points lies that far from the door.
    distance, _ = cKDTree(points[on_door]).query(obs["point_cloud"])
    assert distance.max() < sensing.ISOLATED_RADIUS
    env.close()


def test_crop_cloud_is_deterministic_with_noise_under_a_seed():
    clouds = []
    for seed in (4, 4, 5):
        env = _crop_env(depth_noise="realsense_d435")
        obs, _ = env.reset(seed=seed)
        obs2, *_ = env.step(obs["agent_pos"].copy())  # hold the start pose
        clouds.append((obs["point_cloud"], obs["depth"], obs2["point_cloud"], obs2["scene_point_cloud"]))
        env.close()
    for a, b in zip(clouds[0], clouds[1], strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(clouds[0][1], clouds[2][1])
    assert (clouds[0][1] == 0).any()  # the camera's holes


@pytest.mark.parametrize("depth_noise", ["none", "realsense_d435"])
def test_processor_step_remakes_the_env_crop_cloud(depth_noise):
    """From the env's depth image, its camera's calibration and the joint positions, the step's cloud equals
    the env's crop cloud (same points, same sampling); in millimetres (uint16, as a RealSense gives) too."""
    env = _crop_env(depth_noise=depth_noise, robot="ur5e")
    obs, _ = env.reset(seed=2)
    expert = DoorExpert(env.fps)
    expert.reset(env.privileged_state())
    step = DepthToCloudProcessorStep.for_door_env(env)
    step_mm = DepthToCloudProcessorStep.for_door_env(env, depth_unit="mm")
    for _ in range(25):
        obs, *_ = env.step(expert.act(env.privileged_state()))
    batch = {
        "observation.depth": torch.from_numpy(obs["depth"])[None, None],  # (B, 1, H, W) as a dataset gives
        "observation.joint_positions": torch.from_numpy(obs["joint_positions"])[None],
    }
    cloud = step.observation(dict(batch))["observation.point_cloud"]
    assert cloud.shape == (1, env.num_points, 3) and cloud.dtype == torch.float32
    np.testing.assert_array_equal(cloud[0].numpy(), obs["point_cloud"])
    if depth_noise != "none":  # 1 mm quantised: the same depth in millimetres, up to float rounding
        batch["observation.depth"] = np.rint(obs["depth"] * 1000).astype(np.uint16)[None]
        cloud_mm = step_mm.observation(batch)["observation.point_cloud"][0].numpy()
        nearest = [
            cKDTree(a).query(b)[0]
            for a, b in ((cloud_mm, obs["point_cloud"]), (obs["point_cloud"], cloud_mm))
        ]
        assert max(np.mean(d) for d in nearest) < 0.001  # Chamfer distance (each way) < 1 mm
    env.close()


def test_processor_step_config_round_trips_and_rejects_bad_calibration():
    step_class = ProcessorStepRegistry.get("objectcentric_depth_to_cloud")
    pose = np.eye(4)
    pose[:3, 3] = [0.1, -0.2, 1.0]
    step = step_class(
        intrinsics=[400.0, 400.0, 320.0, 240.0], camera_pose=pose.tolist(), robot="ur5e", depth_unit="mm"
    )
    config = json.loads(json.dumps(step.get_config()))
    assert step_class(**config).get_config() == step.get_config()
    assert config["self_filter_margin"] == DEFAULT_MARGIN and config["robot"] == "ur5e"
    with pytest.raises(ValueError, match="intrinsics"):
        step_class(intrinsics=[400.0, 400.0, 320.0], camera_pose=pose.tolist())
    with pytest.raises(ValueError, match="camera_pose"):
        step_class(intrinsics=[400.0, 400.0, 320.0, 240.0], camera_pose=(2 * pose).tolist())
    with pytest.raises(ValueError, match="depth_unit"):
        step_class(intrinsics=[400.0, 400.0, 320.0, 240.0], camera_pose=pose.tolist(), depth_unit="cm")
    with pytest.raises(ValueError, match="robot="):
        step_class(intrinsics=[400.0, 400.0, 320.0, 240.0], camera_pose=pose.tolist(), robot="kuka")
    with pytest.raises(ValueError, match="joint_positions"):
        step.observation(
            {"observation.depth": torch.zeros(1, 4, 4), "observation.joint_positions": torch.zeros(1, 3)}
        )


@pytest.mark.parametrize(
    ("knob", "value", "match"),
    [
        ("cloud_source", "segmentation", "cloud_source='segmentation'"),
        ("depth_noise", "kinect", "depth_noise='kinect'"),
        ("crop_box_low", (0.0, 0.0), "crop_box_low"),
        ("crop_box_high", (0.0, 0.0, -1.0), "crop_box_low=.* must be below crop_box_high"),
        ("self_filter_margin", -0.01, "self_filter_margin"),
        ("crop_behind_face", 0.0, "crop_behind_face"),
        ("crop_behind_face", float("nan"), "crop_behind_face"),
        ("crop_isolated_radius", 0.0, "crop_isolated_radius"),
        ("crop_isolated_radius", float("inf"), "crop_isolated_radius"),
    ],
)
def test_sensing_knob_errors_name_the_knob(knob, value, match):
    with pytest.raises(ValueError, match=match):
        DoorEnvConfig(**{knob: list(value) if isinstance(value, tuple) else value})
    with pytest.raises(ValueError, match=match):
        DoorEnv(obs_type="clouds", **{knob: value})


def test_env_config_passes_the_sensing_knobs():
    config = DoorEnvConfig(
        cloud_source="crop",
        depth_noise="realsense_d435",
        crop_box_low=[0.0, -0.7, 0.05],
        obs_joint_positions=True,
        obs_depth=True,
        obs_type="clouds",
    )
    kwargs = config.gym_kwargs
    assert kwargs["cloud_source"] == "crop" and kwargs["depth_noise"] == "realsense_d435"
    assert kwargs["crop_box_low"] == (0.0, -0.7, 0.05) and "crop_box_high" not in kwargs
    assert kwargs["self_filter_margin"] == DEFAULT_MARGIN
    assert kwargs["crop_behind_face"] == sensing.BEHIND_FACE_DEPTH
    assert DoorEnvConfig(crop_behind_face=None).gym_kwargs["crop_behind_face"] is None
    assert kwargs["crop_isolated_radius"] == sensing.ISOLATED_RADIUS
    assert DoorEnvConfig(crop_isolated_radius=None).gym_kwargs["crop_isolated_radius"] is None
    assert config.features["joint_positions"].shape == (8,)
    assert config.features["depth"].shape == (128, 128)
    assert config.features_map["depth"] == "observation.depth"


def _opened_door_with_frame(
    rng, angle: float, yaw: float, offset
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A door's front face (0.455 x 0.8 m, hinge at y = 0.2275), its handle bar 8 cm in front near the free edge,
    and the static frame (two posts, a header) in the closed panel's plane, the panel opened by `angle` towards
    the camera side (-x) and the whole turned by `yaw` about the vertical and moved by `offset`.
    Returns the panel + handle points, the frame's points and the handle-side normal, base frame."""
    hinge = np.array([0.0, 0.2275, 0.0])
    panel = np.column_stack(
        [np.zeros(4000), rng.uniform(-0.2275, 0.2275, 4000), rng.uniform(0.05, 0.85, 4000)]
    )
    handle = np.column_stack(
        [np.full(120, -0.08), rng.uniform(-0.2, -0.08, 120), 0.45 + rng.uniform(-0.012, 0.012, 120)]
    )
    posts = [
        np.column_stack([np.full(600, -0.02), y + rng.uniform(-0.02, 0.02, 600), rng.uniform(0.0, 0.92, 600)])
        for y in (-0.2525, 0.2525)
    ]
    header = np.column_stack(
        [np.full(600, -0.02), rng.uniform(-0.2725, 0.2725, 600), rng.uniform(0.88, 0.92, 600)]
    )
    swing = rotation_about_z(-angle)  # the free edge (-y) comes towards -x
    door = (np.concatenate([panel, handle]) - hinge) @ swing.T + hinge
    frame = np.concatenate([*posts, header])
    turn, shift = rotation_about_z(yaw), np.asarray(offset)
    normal = turn @ swing @ np.array([-1.0, 0.0, 0.0])
    return door @ turn.T + shift, frame @ turn.T + shift, normal


def rotation_about_z(angle: float) -> np.ndarray:
    c_, s_ = np.cos(angle), np.sin(angle)
    return np.array([[c_, -s_, 0.0], [s_, c_, 0.0], [0.0, 0.0, 1.0]])


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    angle_deg=st.floats(0.0, 60.0),
    yaw=st.floats(-np.pi, np.pi),
    offset=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.just(0.0)),
)
# Panels opened 8-18 deg whose face lay 2-2.5 deg off the search's directions when they were 5 deg apart: the
# frame's posts won the search, and the frame was kept.
@example(seed=0, angle_deg=13.5, yaw=1.5, offset=(0.0, 0.0, 0.0))
@example(seed=25726, angle_deg=8.79, yaw=-1.727, offset=(0.708, -0.855, 0.0))
def test_behind_face_cut_keeps_the_door_and_drops_the_frame_behind_it(seed, angle_deg, yaw, offset):
    """With the camera in front of the door (on the handle's side), the cut keeps every point of the panel and
    the handle and drops every frame point more than the depth behind the face; from behind, it drops the
    handle instead (a camera only sees the faces turned towards it)."""
    rng = np.random.default_rng(seed)
    door, frame, normal = _opened_door_with_frame(rng, np.deg2rad(angle_deg), yaw, offset)
    points = np.concatenate([door, frame])
    face = np.median(points[:, :2] @ normal[:2])
    camera = door.mean(axis=0) + 1.5 * normal + np.array([0.0, 0.0, 0.6])
    cut = points_behind_face(points, camera, sensing.BEHIND_FACE_DEPTH)
    assert not cut[: len(door)].any()
    depth_behind = face - frame[:, :2] @ normal[:2]
    frame_cut = cut[len(door) :]
    assert frame_cut[depth_behind > sensing.BEHIND_FACE_DEPTH + 0.01].all()
    assert not frame_cut[depth_behind < sensing.BEHIND_FACE_DEPTH - 0.01].any()
    behind = points_behind_face(door, door.mean(axis=0) - 1.5 * normal, sensing.BEHIND_FACE_DEPTH)
    assert behind[-120:].all() and not behind[:-120].any()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_face_cut_stops_refining_once_the_direction_settles(seed, monkeypatch):
    """With depth noise wider than the 1 cm slab the refinement creeps on through many iterations; the face cut's
    (`FACE_CUT_TOLERANCE_DEG`) stops once an iteration turns the direction by less than that, in fewer slab
    fits, within 2.5 deg of the panel's normal (the full refinement: 0.5 deg), which moves the face by at most
    1.2 cm at the edge of the widest panel, well inside the cut's 4 cm."""
    rng = np.random.default_rng(seed)
    door, _, normal = _opened_door_with_frame(rng, np.deg2rad(20.0), 0.3, (0.6, -0.2, 0.0))
    normal = normal[:2] / np.linalg.norm(normal[:2])
    footprint = door[:, :2] + rng.normal(0.0, 0.006, (len(door), 1)) * normal  # D435 at 1.3 m: sigma 6 mm
    fits = []
    densest_slab = panel_face.densest_slab
    monkeypatch.setattr(panel_face, "densest_slab", lambda *args: fits.append(1) or densest_slab(*args))
    full = panel_face.face_normal(footprint)
    full_fits = len(fits)
    fits.clear()
    settled = panel_face.face_normal(footprint, panel_face.FACE_CUT_TOLERANCE_DEG)
    assert len(fits) < full_fits
    for estimate, bound in ((full, 0.5), (settled, 2.5)):
        assert np.rad2deg(np.arccos(min(1.0, abs(estimate @ normal)))) < bound


def window_counts(ordered: np.ndarray) -> np.ndarray:
    """How many of the sorted values (N,) each window `FACE_SLAB_WIDTH` wide, starting at each value, holds (the
    rule that the face search's compiled counts follow, written out)."""
    ends = np.searchsorted(ordered, ordered + panel_face.FACE_SLAB_WIDTH, side="right")
    return ends - np.arange(len(ordered))


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**16), size=st.integers(1, 800), grid=st.sampled_from([None, 0.01, 0.005, 0.0025])
)
def test_face_search_counts_pick_the_first_densest_row_and_window(seed, size, grid):
    """`_densest_row` (the compiled count of `face_normal`'s search) is `np.argmax` of every row's densest-window
    count, and `_densest_start` that of one row's window counts, ties included: values on a grid of the slab
    width (or half, a quarter of it) tie windows at their ends."""
    rng = np.random.default_rng(seed)
    rows = panel_face.FACE_DIRECTIONS
    values = rng.uniform(-1.0, 1.0, (rows, size)) * rng.uniform(0.01, 1.0, (rows, 1))
    values[: rng.integers(0, rows)] += rng.normal(0.0, 0.003, (1, size))  # a few dense rows
    if grid is not None:
        values = np.round(values / grid) * grid + 2.0
    ordered = np.sort(values, axis=1)
    expected = int(np.argmax([window_counts(row).max() for row in ordered]))
    assert panel_face._densest_row(ordered) == expected
    for row in ordered[:4]:  # and the slab's start in one row (`densest_slab`)
        assert panel_face._densest_start(row) == int(np.argmax(window_counts(row)))


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    size=st.integers(1, 800),
    grid=st.sampled_from([None, 0.01, 0.005, 0.0025]),
    far=st.booleans(),
)
def test_face_search_bounds_hold_the_exact_counts_and_pick_the_same_direction(seed, size, grid, far):
    """The face search's compiled bounds (`_slab_count_bounds`) hold every direction's densest-slab count
    between them (the count written out: sort numpy's projections, count each window), and the search that sorts
    only the directions they leave (`_densest_direction`) picks the first direction of the most points, as
    counting every direction does. Footprints of a few faces (one direction holds many points) or of scattered
    points, on a grid of the slab width (or half, a quarter of it) where windows tie at their ends."""
    rng = np.random.default_rng(seed)
    sample = rng.uniform(-1.0, 1.0, (size, 2)) * rng.uniform(0.05, 1.5)
    for _ in range(rng.integers(0, 3)):  # faces: points along a line, a few mm across it
        angle, members = rng.uniform(0.0, np.pi), rng.random(size) < 0.4
        along, across = np.array([np.cos(angle), np.sin(angle)]), np.array([-np.sin(angle), np.cos(angle)])
        spread = rng.normal(0.0, rng.uniform(0.0, 0.006), members.sum())
        sample[members] = np.outer(sample[members] @ along, along) + np.outer(spread + rng.normal(), across)
    if grid is not None:
        sample = np.round(sample / grid) * grid + 0.3
    far = far and size > 1
    if far:  # a point 2 km off the others: too wide a histogram, no bounds (every direction counted)
        sample[0] = 2000.0
    counts = [window_counts(np.sort(sample @ n)).max() for n in panel_face._SEARCH_NORMALS]
    fewest, most = panel_face._slab_count_bounds(
        sample, panel_face._SEARCH_NORMAL_ROWS, panel_face._BOUND_BINS
    )
    assert (fewest <= counts).all() and (counts <= most).all()
    assert not far or (fewest == 0).all()
    assert panel_face._densest_direction(sample) == int(np.argmax(counts))


@pytest.mark.parametrize("angle_deg", [0.0, 20.0, 45.0])
def test_crop_cloud_of_an_opened_door_keeps_the_door_frame_signed_by_the_handle(angle_deg):
    """The crop cloud of the door opened as far as the expert opens it gives the policy's door frame the same
    handle-side normal as the exact mask cloud: the door frame behind the panel is cut away."""
    rotations = {}
    for source in ("mask", "crop"):
        env = DoorEnv(obs_type="clouds", cloud_source=source, placement_noise=False)
        env.reset(seed=0)
        env.set_door_angle(np.deg2rad(angle_deg))
        obs, _ = env._observe(ik_clamped=False)
        rotations[source] = door_rotation_from_points(obs["point_cloud"])
        env.close()
    cos = rotations["mask"][:, 0] @ rotations["crop"][:, 0]
    assert cos > np.cos(np.deg2rad(3.0))
