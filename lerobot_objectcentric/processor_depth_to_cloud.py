"""Registered step `objectcentric_depth_to_cloud`: a depth camera's frame and the arm's joints -> the door cloud.

What `cloud_source="crop"` does inside the door env, for frames that come from elsewhere (a real RealSense
camera, a recorded dataset): deproject the depth with the camera's calibration, keep the points in the crop
box above the floor, remove the robot's own points with the self-filter of its description placed at its
joint positions, what lies behind the door's face and isolated points, and farthest-point sample the rest.
It calls the env's own functions (`gym_door.sensing.door_points_from_depth`,
`gym_door.self_filter.SelfFilter`, `gym_door.sensing.farthest_point_sample`): one implementation for both.
Saved with the checkpoint's processors, so a policy carries its sensing with it.
"""

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import ObservationProcessorStep, ProcessorStepRegistry

from gym_door import sensing
from gym_door.self_filter import DEFAULT_MARGIN, SelfFilter
from lerobot_objectcentric.constants import OBS_POINT_CLOUD
from lerobot_objectcentric.env_config import OBS_DEPTH, OBS_JOINT_POSITIONS

DEPTH_UNITS = {"m": 1.0, "mm": 0.001}  # LeRobot's depth units (`DatasetConfig.depth_output_unit`)


@ProcessorStepRegistry.register(name="objectcentric_depth_to_cloud")
@dataclass
class DepthToCloudProcessorStep(ObservationProcessorStep):
    """Makes the door cloud (B, num_points, 3) [m, base frame] from a depth image and the arm's joints.

    Attributes:
        intrinsics: `[fx, fy, cx, cy]` [px] of the depth image (pixel centres at integer (u, v); a RealSense
            reports them per stream, `rs.video_stream_profile.get_intrinsics()`).
        camera_pose: (4, 4) pose of the depth camera's optical frame (x right, y down, z forward) in the
            robot's base frame [m]: the hand-eye calibration.
        robot: arm description of the self-filter, a key of `gym_door.robots.ROBOTS` ("panda", "ur5e").
        crop_box_low, crop_box_high: the crop box's corners [m] in the base frame (its low z cuts the floor);
            default `gym_door.sensing.CROP_BOX_LOW` / `CROP_BOX_HIGH`, the door env's.
        self_filter_margin: inflation of the arm's collision geoms [m].
        crop_behind_face: points more than this [m] behind the door's face, as the camera sees it, are cut
            (`gym_door.panel_face`); None keeps them. Default the door env's.
        crop_isolated_radius: points with no other point within this [m] are dropped (stray depth samples,
            `gym_door.sensing.isolated_points`); None keeps them. Default the door env's.
        num_points: points of the output cloud (fewer found are padded by repeats drawn from `seed`).
        depth_key: observation key of the depth image, (H, W), (B, H, W), (B, 1, H, W) or (B, H, W, 1).
        depth_unit: "m" or "mm" (LeRobot's RealSense camera gives uint16 millimetres; datasets give the
            `--dataset.depth_output_unit`, "mm" by default). Holes are 0.
        joint_positions_key: observation key of (n_joints + 1,) or (B, n_joints + 1): the arm's joints [rad]
            in the description's order and the gripper's pad distance [m].
        output_key: observation key the cloud is written to.
        seed: seed of the padding draws.
    """

    intrinsics: list[float] | None = None
    camera_pose: list[list[float]] | None = None
    robot: str = "panda"
    crop_box_low: list[float] = field(default_factory=lambda: sensing.CROP_BOX_LOW.tolist())
    crop_box_high: list[float] = field(default_factory=lambda: sensing.CROP_BOX_HIGH.tolist())
    self_filter_margin: float = DEFAULT_MARGIN
    crop_behind_face: float | None = sensing.BEHIND_FACE_DEPTH
    crop_isolated_radius: float | None = sensing.ISOLATED_RADIUS
    num_points: int = 1024
    depth_key: str = OBS_DEPTH
    depth_unit: str = "m"
    joint_positions_key: str = OBS_JOINT_POSITIONS
    output_key: str = OBS_POINT_CLOUD
    seed: int = 0

    def __post_init__(self) -> None:
        intrinsics = np.asarray(self.intrinsics if self.intrinsics is not None else [], dtype=np.float64)
        if intrinsics.shape != (4,) or not np.all(np.isfinite(intrinsics)) or np.any(intrinsics[:2] <= 0):
            raise ValueError(
                f"intrinsics must be [fx, fy, cx, cy] [px] with fx, fy > 0, got {self.intrinsics}"
            )
        pose = np.asarray(self.camera_pose if self.camera_pose is not None else [], dtype=np.float64)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)) or not _is_rigid(pose):
            raise ValueError(
                f"camera_pose must be a rigid (4, 4) camera-to-base transform, got {self.camera_pose}"
            )
        if self.depth_unit not in DEPTH_UNITS:
            raise ValueError(
                f"depth_unit={self.depth_unit!r} is unknown; choose one of {sorted(DEPTH_UNITS)}."
            )
        if not (isinstance(self.num_points, int) and self.num_points >= 1):
            raise ValueError(f"num_points must be a positive integer, got {self.num_points!r}")
        self._intrinsics = sensing.Intrinsics(*intrinsics.tolist())
        self._position, self._rotation = pose[:3, 3], pose[:3, :3]
        self._low, self._high = sensing.validate_box(self.crop_box_low, self.crop_box_high)
        sensing.validate_behind_face(self.crop_behind_face)
        sensing.validate_isolated_radius(self.crop_isolated_radius)
        self._self_filter = SelfFilter(self.robot, self.self_filter_margin)
        self._rng = np.random.default_rng(self.seed)

    @classmethod
    def for_door_env(cls, env: Any, **overrides: Any) -> "DepthToCloudProcessorStep":
        """The step that remakes `env`'s crop cloud from its `depth` and `joint_positions` observations
        (`obs_depth=True`, `obs_joint_positions=True`): a `gym_door.env.DoorEnv` (unwrapped) after `reset`."""
        intrinsics, pose = env.camera_calibration()
        settings = {
            "intrinsics": list(intrinsics),
            "camera_pose": pose.tolist(),
            "robot": env.arm.name,
            "crop_box_low": env.crop_box_low.tolist(),
            "crop_box_high": env.crop_box_high.tolist(),
            "crop_behind_face": env.crop_behind_face,
            "crop_isolated_radius": env.crop_isolated_radius,
            "num_points": env.num_points,
        }
        if env.self_filter is not None:
            settings["self_filter_margin"] = env.self_filter.margin
        return cls(**{**settings, **overrides})

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        depth = self._depth(observation)  # (B, H, W) [m]
        joints = _tensor(observation, self.joint_positions_key)
        n_joints = self._self_filter.num_joints
        if joints.shape[-1] != n_joints:
            raise ValueError(
                f"{self.joint_positions_key!r} must end in {n_joints} values ({self.robot}'s joints [rad] and the "
                f"pad distance [m]), got shape {tuple(joints.shape)}"
            )
        joints = joints.reshape(-1, n_joints)
        if len(joints) != len(depth):
            raise ValueError(
                f"{self.joint_positions_key!r} has {len(joints)} rows for {len(depth)} depth images"
            )
        clouds = []
        for image, q in zip(depth, joints.double().cpu().numpy(), strict=True):
            self._self_filter.place(q)
            points = sensing.door_points_from_depth(
                image,
                self._intrinsics,
                self._position,
                self._rotation,
                self._low,
                self._high,
                self._self_filter.contains,
                self.crop_behind_face,
                self.crop_isolated_radius,
            )
            clouds.append(sensing.farthest_point_sample(points, self.num_points, self._rng))
        device = torch.as_tensor(observation[self.depth_key]).device
        observation[self.output_key] = torch.from_numpy(np.stack(clouds)).to(device)  # (B, num_points, 3)
        return observation

    def _depth(self, observation: dict[str, Any]) -> np.ndarray:
        depth = _tensor(observation, self.depth_key)
        if depth.ndim == 4 and 1 in (depth.shape[1], depth.shape[3]):
            depth = depth.squeeze(1) if depth.shape[1] == 1 else depth.squeeze(3)
        elif depth.ndim == 2:
            depth = depth.unsqueeze(0)
        if depth.ndim != 3:
            raise ValueError(
                f"{self.depth_key!r} must be one depth channel per image, got shape {tuple(depth.shape)}"
            )
        return depth.cpu().numpy().astype(np.float64) * DEPTH_UNITS[self.depth_unit]

    def get_config(self) -> dict[str, Any]:
        return {
            "intrinsics": [float(v) for v in self.intrinsics],
            "camera_pose": [[float(v) for v in row] for row in self.camera_pose],
            "robot": self.robot,
            "crop_box_low": [float(v) for v in self.crop_box_low],
            "crop_box_high": [float(v) for v in self.crop_box_high],
            "self_filter_margin": float(self.self_filter_margin),
            "crop_behind_face": _optional_float(self.crop_behind_face),
            "crop_isolated_radius": _optional_float(self.crop_isolated_radius),
            "num_points": self.num_points,
            "depth_key": self.depth_key,
            "depth_unit": self.depth_unit,
            "joint_positions_key": self.joint_positions_key,
            "output_key": self.output_key,
            "seed": self.seed,
        }

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        observation_features = features.setdefault(PipelineFeatureType.OBSERVATION, {})
        observation_features[self.output_key] = PolicyFeature(FeatureType.STATE, (self.num_points, 3))
        return features


def _tensor(observation: dict[str, Any], key: str) -> torch.Tensor:
    if key not in observation:
        raise ValueError(f"observation has no {key!r}; keys present: {sorted(observation)}")
    value = observation[key]
    if isinstance(value, np.ndarray) and value.dtype == np.uint16:
        value = value.astype(np.int32)  # torch has few uint16 ops
    value = torch.as_tensor(value)
    return value.to(torch.int32) if value.dtype == torch.uint16 else value


def _is_rigid(pose: np.ndarray) -> bool:
    rotation = pose[:3, :3]
    return (
        np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-4)
        and np.linalg.det(rotation) > 0
        and np.allclose(pose[3], [0.0, 0.0, 0.0, 1.0])
    )


def _optional_float(value: float | None) -> float | None:
    return None if value is None else float(value)
