"""The fixed camera whose depth + segmentation make the clouds of `metaworld_pointcloud`.

MetaWorld's named cameras see the objects small (a faucet in ~100 pixels of a 128 x 128 image) or from above;
this one looks at the middle of the five tasks' placement ranges from the front right, over the table, so
the arm (which comes from the left of it) hides little of the object's front. It is a MuJoCo free camera, so
MetaWorld's model and its cameras are left as they are.
"""

import mujoco
import numpy as np

from gym_door.rendering import SegmentationRenderer

# Free-camera pose: looks at `lookat` [m] from `distance` [m], azimuth / elevation [deg] (MuJoCo's convention).
CLOUD_CAMERA = {"lookat": (0.0, 0.8, 0.12), "distance": 1.1, "azimuth": 135.0, "elevation": -30.0}


class CloudCamera(SegmentationRenderer):
    """Renders the cloud camera: metric depth + geom ids from one segmentation pass, and colour (shadows and
    multisampling off). What is drawn is `mujoco.Renderer`'s default (geom and site groups 0-2)."""

    def __init__(self, model: mujoco.MjModel):
        # Software rendering: shadows and 4x multisampling cost ~10x the colour image's time here.
        model.vis.quality.shadowsize = 0
        model.vis.quality.offsamples = 0
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = CLOUD_CAMERA["lookat"]
        camera.distance = CLOUD_CAMERA["distance"]
        camera.azimuth = CLOUD_CAMERA["azimuth"]
        camera.elevation = CLOUD_CAMERA["elevation"]
        super().__init__(model, camera, model.vis.global_.offheight, model.vis.global_.offwidth)
        self._option = mujoco.MjvOption()
        self.fovy = float(model.vis.global_.fovy)
        self.position, self.rotation = camera_pose(**CLOUD_CAMERA)

    def depth_and_geoms(self, data: mujoco.MjData, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
        """Depth along the optical axis [m] float32 (H, W) and the geom id per pixel int32 (H, W), -1 where no
        geom is drawn; row 0 at the top."""
        return self._depth_and_geoms(data, height, width, self._option, key=None)

    def rgb(self, data: mujoco.MjData, height: int, width: int) -> np.ndarray:
        """Colour image uint8 (H, W, 3), row 0 at the top."""
        return self._rgb(data, height, width, self._option)


def camera_pose(
    lookat: tuple[float, float, float], distance: float, azimuth: float, elevation: float
) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) [m] and camera-to-world rotation (3, 3) of a MuJoCo free camera (it looks along its -Z,
    +Y up in the image), as `mjv_updateScene` places it."""
    az, el = np.deg2rad(azimuth), np.deg2rad(elevation)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    up = np.array([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), np.cos(el)])
    right = np.cross(forward, up)
    position = np.asarray(lookat, dtype=np.float64) - distance * forward
    return position, np.stack([right, up, -forward], axis=1)
