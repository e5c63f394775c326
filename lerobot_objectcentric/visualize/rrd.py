"""An episode as a Rerun recording (`.rrd`; open it with `rerun FILE.rrd`), one time step per control step.

Entities, base frame [m]: `world/door_cloud` (points coloured by contact, with the per-point contact
probability or label as `contact`), `world/contact_point` (p*), `world/door_frame` (arrows: R's rows at
p*), `world/chunk` (the chunk's end-effector targets), `world/gripper` (the current end-effector pose),
`world/camera` (pinhole at the camera's pose) with `world/camera/image` (RGB at the render size, JPEG), `depth`
(observation-size depth [m]) and `hinge_angle_deg` / `success` (time series).
"""

from pathlib import Path

import numpy as np

from gym_door.rotations import rot6d_to_matrix
from lerobot_objectcentric.visualize.episode import Episode
from lerobot_objectcentric.visualize.overlay import (
    AXIS_COLOURS,
    AXIS_LENGTH,
    CHUNK_COLOUR,
    CONTACT_POINT_COLOUR,
    contact_colours,
)


def _import_rerun():
    try:
        import rerun as rr
    except ImportError as error:
        raise ImportError(
            "--rerun=true needs the Rerun SDK: pip install 'lerobot_policy_objectcentric[viz]' "
            "(or pip install 'rerun-sdk>=0.24,<0.34', the range LeRobot's viewer supports)."
        ) from error
    return rr


def write_rrd(episode: Episode, path: Path) -> None:
    """Write `episode` to the Rerun file `path`."""
    rr = _import_rerun()
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("lerobot-door-visualize")
    rec.save(path)
    height, width = episode.frames[0].image.shape[:2]
    # MuJoCo's camera frame: X right, Y up, looking along -Z (RUB).
    rec.log(
        "world/camera",
        rr.Transform3D(translation=episode.camera.position, mat3x3=episode.camera.rotation),
        rr.Pinhole(
            fov_y=np.deg2rad(episode.camera.fovy_deg),
            aspect_ratio=width / height,
            resolution=[width, height],
            camera_xyz=rr.ViewCoordinates.RUB,
        ),
        static=True,
    )
    rec.log("description", rr.TextDocument(episode.title), static=True)
    for frame in episode.frames:
        rec.set_time("step", sequence=frame.step)
        rec.log("world/camera/image", rr.Image(frame.image).compress(jpeg_quality=90))
        if frame.depth is not None:
            rec.log("depth", rr.DepthImage(frame.depth, meter=1.0))
        rec.log("hinge_angle_deg", rr.Scalars(np.rad2deg(frame.door_angle)))
        rec.log("success", rr.Scalars(float(frame.is_success)))
        rotation = rot6d_to_matrix(frame.gripper[3:9])
        rec.log(
            "world/gripper",
            rr.Arrows3D(
                origins=np.repeat(frame.gripper[None, :3], 3, axis=0),
                vectors=AXIS_LENGTH * rotation.T,
                colors=AXIS_COLOURS,
            ),
            rr.AnyValues(gripper_width_m=float(frame.gripper[9])),
        )
        if frame.cloud is not None and frame.contact is not None:
            rec.log(
                "world/door_cloud",
                rr.Points3D(frame.cloud, colors=contact_colours(frame.contact), radii=0.003),
                rr.AnyValues(contact=frame.contact.astype(np.float32)),
            )
        if frame.contact_point is not None:
            rec.log(
                "world/contact_point",
                rr.Points3D([frame.contact_point], colors=[CONTACT_POINT_COLOUR], radii=0.012),
            )
            if frame.door_rotation is not None:
                rec.log(
                    "world/door_frame",
                    rr.Arrows3D(
                        origins=np.repeat(frame.contact_point[None], 3, axis=0),
                        vectors=AXIS_LENGTH * frame.door_rotation,
                        colors=AXIS_COLOURS,
                    ),
                )
        if frame.chunk is not None and len(frame.chunk):
            rec.log("world/chunk", rr.LineStrips3D([frame.chunk[:, :3]], colors=[CHUNK_COLOUR], radii=0.002))
    rec.flush()
