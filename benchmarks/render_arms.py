"""Picture each arm at the door, and each door placement, for the README with the env's own `render()`.

    MUJOCO_GL=egl python benchmarks/render_arms.py --output_dir docs/images
    MUJOCO_GL=egl python benchmarks/render_arms.py --output_dir docs/images --placements

Writes `arm_<robot>.png` per arm: left the task's `front` camera (what the policies see), right a side
view (the `camera_xyz` / `camera_lookat` knobs) that shows the grasp. The scripted expert runs on the
nominal placement (no noise, seed 0) for `--steps` control steps, so every arm is shown at the same
moment of the same episode. With `--placements` it writes `placement_v<V>.png` instead: the `front`
camera at the first step of variations 1-4 (Panda, nominal placement), what every policy sees first.
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from PIL import Image

from gym_door.env import DoorEnv
from gym_door.expert import DoorExpert
from gym_door.robots import ROBOTS
from gym_door.variations import DEFAULT_CAMERA_LOOKAT, DEFAULT_CAMERA_XYZ

SIDE_CAMERA = {"camera_xyz": (0.45, -0.9, 0.7), "camera_lookat": (0.45, 0.0, 0.5)}  # [m]
FRONT_CAMERA = {"camera_xyz": DEFAULT_CAMERA_XYZ, "camera_lookat": DEFAULT_CAMERA_LOOKAT}


def render_arm(robot: str, variation: int, steps: int, size: int, camera: dict) -> np.ndarray:
    """The image of `camera`, uint8 (size, size, 3), after `steps` expert steps."""
    env = DoorEnv(
        variation=variation,
        robot=robot,
        obs_type="state",
        placement_noise=False,
        terminate_on_success=False,
        render_height=size,
        render_width=size,
        **camera,
    )
    env.reset(seed=0)
    expert = DoorExpert(env.fps)
    expert.reset(env.privileged_state())
    for _ in range(steps):
        env.step(expert.act(env.privileged_state()))
    frame = env.render().copy()
    env.close()
    return frame


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output_dir", type=Path, default=Path("docs/images"))
    parser.add_argument("--robots", nargs="+", choices=sorted(ROBOTS), default=sorted(ROBOTS))
    parser.add_argument("--variation", type=int, default=1)
    parser.add_argument("--steps", type=int, default=40, help="control steps (10 Hz): 40 = door ~25 deg open")
    parser.add_argument("--size", type=int, default=256, help="height and width of each view [px]")
    parser.add_argument("--placements", action="store_true", help="the four door placements instead")
    args = parser.parse_args()
    args.output_dir.mkdir(parents=True, exist_ok=True)
    if args.placements:
        for variation in (1, 2, 3, 4):
            _save(
                render_arm("panda", variation, 0, args.size, FRONT_CAMERA),
                args.output_dir / f"placement_v{variation}.png",
            )
        return
    for robot in args.robots:
        path = args.output_dir / f"arm_{robot}.png"
        views = [
            render_arm(robot, args.variation, args.steps, args.size, c) for c in (FRONT_CAMERA, SIDE_CAMERA)
        ]
        _save(np.concatenate(views, axis=1), path)


def _save(image: np.ndarray, path: Path) -> None:
    # A 256-colour palette keeps each picture small (~3x smaller than full colour).
    Image.fromarray(image).quantize(256).save(path, optimize=True)
    print(f"{path}: {path.stat().st_size / 1024:.0f} KB")


if __name__ == "__main__":
    main()
