"""The annotated camera video of an episode: every frame with the overlay of `overlay.draw_overlay`."""

from pathlib import Path

import numpy as np
from lerobot.utils.io_utils import write_video

from lerobot_objectcentric.visualize.episode import Episode, FrameView
from lerobot_objectcentric.visualize.overlay import draw_overlay


def frame_text(episode: Episode, frame: FrameView) -> list[str]:
    """The corner text: step, hinge angle, success."""
    return [
        f"step {frame.step}  t={frame.step / episode.fps:.1f} s",
        f"hinge {np.rad2deg(frame.door_angle):.1f} deg  {'OPEN (success)' if frame.is_success else 'not open'}",
    ]


def annotate(episode: Episode, frame: FrameView, text: bool = True) -> np.ndarray:
    """`frame.image` with the cloud (coloured by contact), p*, the door frame at p* and the chunk drawn on."""
    return draw_overlay(
        frame.image,
        episode.camera,
        cloud=frame.cloud,
        contact=frame.contact,
        contact_point=frame.contact_point,
        door_rotation=frame.door_rotation,
        chunk=frame.chunk,
        text=frame_text(episode, frame) if text else None,
    )


def write_episode_video(episode: Episode, path: Path) -> None:
    """MP4 (libx264, LeRobot's writer) of the annotated frames at the episode's control rate."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_video(path, [annotate(episode, frame) for frame in episode.frames], fps=episode.fps)
