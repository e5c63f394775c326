"""Registered LeRobot processor steps of the object-centric policy: point-cloud resampling, door pose.

The point-cloud step runs in the policy pre-processor before the normaliser. The door rotation, the contact
point and the contact-frame transform of state and action live in the policy: at inference p* comes from
the policy's own segmentation network, the inverse transform must use the frame of the observation each
queued chunk was predicted from, and R is only needed when a chunk is predicted.
"""

from dataclasses import dataclass, field
from typing import Any

import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import ObservationProcessorStep, ProcessorStepRegistry
from torch import Tensor

from lerobot_objectcentric.constants import OBS_DOOR_ROTATION, OBS_POINT_CLOUD
from lerobot_objectcentric.geometry import door_rotations
from lerobot_objectcentric.pointcloud import resample_points


def _get_cloud(observation: dict[str, Any], key: str) -> Tensor:
    """The cloud under `key` as a finite (B, N, 3) tensor (batch dimension added when missing)."""
    if key not in observation:
        raise ValueError(f"observation has no {key!r}; keys present: {sorted(observation)}")
    cloud = torch.as_tensor(observation[key])
    if cloud.ndim == 2:
        cloud = cloud.unsqueeze(0)
    if cloud.ndim != 3 or cloud.shape[-1] != 3:
        raise ValueError(f"{key!r} must be (N, 3) or (B, N, 3), got shape {tuple(observation[key].shape)}")
    if cloud.shape[1] == 0:
        raise ValueError(f"{key!r} is empty (no points)")
    if not torch.isfinite(cloud).all():
        raise ValueError(f"{key!r} contains NaN or inf ({int((~torch.isfinite(cloud)).sum())} values)")
    return cloud


@ProcessorStepRegistry.register(name="objectcentric_point_cloud")
@dataclass
class PointCloudProcessorStep(ObservationProcessorStep):
    """Brings point clouds to a fixed size with a batch dimension.

    Accepts any number of points: crops to `crop_box`, then farthest-point samples down or repeats
    (seeded) up to `num_points` (`pointcloud.resample_points`). Batches that are already
    (B, num_points, 3) without a crop box (training batches from the dataset) pass through unchanged.

    Attributes:
        keys: observation keys holding (N, 3) or (B, N, 3) clouds [m].
        num_points: number of points per cloud after the step.
        crop_box: `[[xmin, ymin, zmin], [xmax, ymax, zmax]]` [m] in the base frame, or None for no crop.
        seed: seed of the upsampling generator.
    """

    keys: list[str] = field(default_factory=lambda: [OBS_POINT_CLOUD])
    num_points: int = 1024
    crop_box: list[list[float]] | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if self.num_points < 1:
            raise ValueError(f"num_points must be >= 1, got {self.num_points}")
        if self.crop_box is not None:
            box = torch.as_tensor(self.crop_box, dtype=torch.float64)
            if box.shape != (2, 3) or not torch.isfinite(box).all() or (box[0] > box[1]).any():
                raise ValueError(
                    f"crop_box must be [[xmin, ymin, zmin], [xmax, ymax, zmax]], got {self.crop_box}"
                )

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        for key in self.keys:
            cloud = _get_cloud(observation, key)
            if self.crop_box is None and cloud.shape[1] == self.num_points:
                observation[key] = cloud
                continue
            box = None if self.crop_box is None else (tuple(self.crop_box[0]), tuple(self.crop_box[1]))
            try:
                samples = [resample_points(c, self.num_points, box, self.seed) for c in cloud]
            except ValueError as error:
                raise ValueError(f"{key!r}: {error}") from error
            observation[key] = torch.stack(samples)  # (B, num_points, 3)
        return observation

    def get_config(self) -> dict[str, Any]:
        return {
            "keys": list(self.keys),
            "num_points": self.num_points,
            "crop_box": self.crop_box,
            "seed": self.seed,
        }

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        observation_features = features.get(PipelineFeatureType.OBSERVATION, {})
        for key in self.keys:
            if key in observation_features:
                observation_features[key] = PolicyFeature(
                    observation_features[key].type, (self.num_points, 3)
                )
        return features


@ProcessorStepRegistry.register(name="objectcentric_door_pose")
@dataclass
class DoorPoseProcessorStep(ObservationProcessorStep):
    """Estimates the door rotation of section 3.3 from the door cloud.

    Writes `observation.door_rotation` (B, 3, 3), the world-to-door rotation `R = R_door^T`
    (`geometry.door_rotation_from_points`), float32 on the cloud's device. The objectcentric_act
    pre-processor no longer includes it (the policy fits R when it predicts a chunk, not on every control
    step); it stays registered so that checkpoints saved with it load.

    Attributes:
        enabled: False writes the identity (ablation `use_object_frame=false`: the base frame).
        point_cloud_key: observation key of the (B, N, 3) door cloud in the base frame [m].
    """

    enabled: bool = True
    point_cloud_key: str = OBS_POINT_CLOUD

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        cloud = _get_cloud(observation, self.point_cloud_key)
        if self.enabled:
            try:
                rotation = door_rotations(cloud)
            except ValueError as error:
                raise ValueError(f"{self.point_cloud_key!r}: {error}") from error
        else:
            eye = torch.eye(3, dtype=torch.float32, device=cloud.device)
            rotation = eye.expand(cloud.shape[0], 3, 3).clone()
        observation[OBS_DOOR_ROTATION] = rotation
        return observation

    def get_config(self) -> dict[str, Any]:
        return {"enabled": self.enabled, "point_cloud_key": self.point_cloud_key}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        features.setdefault(PipelineFeatureType.OBSERVATION, {})[OBS_DOOR_ROTATION] = PolicyFeature(
            FeatureType.STATE, (3, 3)
        )
        return features
