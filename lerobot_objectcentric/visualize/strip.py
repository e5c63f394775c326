"""A strip of key frames in the form of the paper's Figure 4-4: each column the annotated camera image over
a 3-D view of the door cloud (coloured by contact), p*, the door frame at p* and the chunk's trajectory."""

import io
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from lerobot_objectcentric.visualize.episode import Episode, FrameView
from lerobot_objectcentric.visualize.overlay import AXIS_LENGTH, CONTACT_COLORMAP, Camera
from lerobot_objectcentric.visualize.video import annotate, frame_text

AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")


def key_frames(end: int, count: int) -> list[int]:
    """`count` frame indices spread evenly over frames 0..`end` (fewer when there are fewer frames)."""
    return sorted({round(float(i)) for i in np.linspace(0, end, min(count, end + 1))})


def _camera_view(camera: Camera) -> tuple[float, float]:
    """(elev, azim) [deg] that look at the scene from the camera's side (matplotlib's eye direction)."""
    eye = camera.rotation[:, 2]  # camera +Z points backwards, from the scene to the camera
    return float(np.rad2deg(np.arcsin(np.clip(eye[2], -1, 1)))), float(np.rad2deg(np.arctan2(eye[1], eye[0])))


def _plot_3d(ax, episode: Episode, frame: FrameView) -> None:
    """Cloud, p*, door frame, chunk and gripper of `frame` in base-frame metres, equal axis scales."""
    shown = [frame.gripper[None, :3]]
    if frame.cloud is not None:
        if frame.contact is None:
            ax.scatter(*frame.cloud.T, s=1, c="0.6", depthshade=False)
        else:
            # Likely contact points larger: matplotlib sorts 3-D points by depth, not by drawing order.
            ax.scatter(
                *frame.cloud.T, s=1 + 20 * frame.contact, c=frame.contact, cmap=CONTACT_COLORMAP, vmin=0, vmax=1,
                depthshade=False,
            )  # fmt: skip
        shown.append(frame.cloud)
    if frame.chunk is not None and len(frame.chunk):
        ax.plot(*frame.chunk[:, :3].T, color="c", lw=1.5, marker=".", ms=2)
        shown.append(frame.chunk[:, :3])
    ax.scatter(*frame.gripper[:3], s=25, c="k", marker="s", depthshade=False)
    if frame.contact_point is not None:
        ax.scatter(*frame.contact_point, s=80, c="m", marker="*", depthshade=False)
        if frame.door_rotation is not None:
            for axis in range(3):
                ax.quiver(
                    *frame.contact_point, *(AXIS_LENGTH * frame.door_rotation[axis]),
                    color=AXIS_COLOURS[axis], lw=1.5,
                )  # fmt: skip
    points = np.concatenate(shown)
    centre, half = points.mean(axis=0), max(0.5 * np.ptp(points, axis=0).max(), 0.05)
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half))
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(*_camera_view(episode.camera))
    ax.set_xlabel("x [m]", fontsize=7, labelpad=-8)
    ax.set_ylabel("y [m]", fontsize=7, labelpad=-8)
    ax.set_zlabel("z [m]", fontsize=7, labelpad=-8)
    ax.tick_params(labelsize=5, pad=-3)


def write_strip(episode: Episode, path: Path, count: int = 4) -> list[int]:
    """Write the PNG strip of `count` key frames, from the first frame to the first one with the door open
    (approach, grasp, pull; the last frame if it never opens), as a 256-colour PNG; return their indices."""
    opened = [i for i, frame in enumerate(episode.frames) if frame.is_success]
    indices = key_frames(opened[0] if opened else len(episode.frames) - 1, count)
    fig = Figure(figsize=(3.0 * len(indices), 6.4), dpi=110)
    for column, index in enumerate(indices):
        frame = episode.frames[index]
        image_ax = fig.add_subplot(2, len(indices), column + 1)
        image_ax.imshow(annotate(episode, frame, text=False))
        image_ax.set_title("\n".join(frame_text(episode, frame)), fontsize=7)
        image_ax.axis("off")
        _plot_3d(fig.add_subplot(2, len(indices), len(indices) + column + 1, projection="3d"), episode, frame)
    legend = "cyan: the chunk being executed (end-effector targets); black square: gripper"
    if episode.contact_kind is not None:
        legend = (
            f"door cloud coloured by contact {episode.contact_kind} (dark 0 -> yellow 1); "
            f"magenta: p*; red/green/blue: door frame X/Y/Z at p*; {legend}"
        )
    fig.suptitle(f"{episode.title}\n{legend}", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    Image.open(buffer).convert("RGB").quantize(256).save(path, optimize=True)  # a third of the size
    return indices
