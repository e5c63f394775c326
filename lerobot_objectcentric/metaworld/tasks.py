"""The MetaWorld tasks of `--env.type=metaworld_pointcloud`: their objects, placement ranges and success rules.

Pure data and numpy: importing this needs no MetaWorld. Positions are in MetaWorld's world frame, which is the
Sawyer's base frame (its `base` body sits at the world origin, unrotated), in metres.
"""

from dataclasses import dataclass

import numpy as np

# [m] `hand_low` / `hand_high` of the five tasks (the mocap target is clipped to this box; faucet: z from -0.15).
HAND_LOW = np.array([-0.5, 0.40, 0.05])
HAND_HIGH = np.array([0.5, 1.0, 0.5])
YAW_RANGE_DEG = (-45.0, 45.0)  # `object_yaw_deg`: the object turned about the vertical through its origin
PLACEMENT_XY_NOISE = 0.02  # [m] per-episode noise of `placement_noise`, as in the door world
PLACEMENT_YAW_NOISE_DEG = 3.0


@dataclass(frozen=True)
class TaskSpec:
    """One articulated object of MetaWorld.

    Attributes:
        root_body: Body whose subtree is the object (its geoms make `point_cloud`); placed by MetaWorld at the
            task's random vector, turned by `object_yaw_deg` here.
        joint: The object's joint (the one degree of freedom the task moves).
        part: ("geom" | "site" | "body", name): the point of the moving part that MetaWorld's success check
            reads (`_get_pos_objects`).
        part_offset: (3,) [m] offset MetaWorld adds to that point, in the object's frame (world axes when unturned).
        rule: How MetaWorld compares that point with its target: "x", "z" (one coordinate) or "norm" (distance).
        radius: [m] success threshold of that comparison.
        mw_low, mw_high: MetaWorld's own placement range (`obj_low` / `obj_high`, x, y, z) [m].
        xy_low, xy_high: The range `object_xy` accepts [m]: MetaWorld's range widened as far as the part's closed
            and goal positions stay inside `HAND_LOW` / `HAND_HIGH` by their MetaWorld offsets (estimated from
            those offsets; the scripted policy has not been run at the range's corners).
    """

    root_body: str
    joint: str
    part: tuple[str, str]
    part_offset: tuple[float, float, float]
    rule: str
    radius: float
    mw_low: tuple[float, float, float]
    mw_high: tuple[float, float, float]
    xy_low: tuple[float, float]
    xy_high: tuple[float, float]

    @property
    def centre_xy(self) -> tuple[float, float]:
        """The centre of MetaWorld's range: the recorder's one training placement."""
        return tuple(float((lo + hi) / 2) for lo, hi in zip(self.mw_low[:2], self.mw_high[:2], strict=True))

    @property
    def object_z(self) -> float:
        return float((self.mw_low[2] + self.mw_high[2]) / 2)


TASKS: dict[str, TaskSpec] = {
    "door-open-v3": TaskSpec(
        root_body="door",
        joint="doorjoint",
        part=("geom", "handle"),
        part_offset=(0.0, 0.0, 0.0),
        rule="x",
        radius=0.08,
        mw_low=(0.0, 0.85, 0.15),
        mw_high=(0.1, 0.95, 0.15),
        xy_low=(-0.1, 0.75),
        xy_high=(0.25, 1.0),
    ),
    "drawer-open-v3": TaskSpec(
        root_body="drawer",
        joint="goal_slidey",
        part=("body", "drawer_link"),
        part_offset=(0.0, -0.16, 0.0),
        rule="norm",
        radius=0.03,
        mw_low=(-0.1, 0.9, 0.0),
        mw_high=(0.1, 0.9, 0.0),
        xy_low=(-0.3, 0.8),
        xy_high=(0.3, 0.95),
    ),
    "window-open-v3": TaskSpec(
        root_body="window",
        joint="window_slide",
        part=("site", "handleOpenStart"),
        part_offset=(0.0, 0.0, 0.0),
        rule="x",
        radius=0.05,
        mw_low=(-0.1, 0.7, 0.16),
        mw_high=(0.1, 0.9, 0.16),
        xy_low=(-0.3, 0.65),
        xy_high=(0.2, 0.95),
    ),
    "faucet-open-v3": TaskSpec(
        root_body="faucetBase",
        joint="knob_Joint_1",
        # `_get_pos_objects` adds (0, 0, -0.01) to the site, `compute_reward` (-0.04, 0, 0.03) to that.
        part=("site", "handleStartOpen"),
        part_offset=(-0.04, 0.0, 0.02),
        rule="norm",
        radius=0.07,
        mw_low=(-0.05, 0.8, 0.0),
        mw_high=(0.05, 0.85, 0.0),
        xy_low=(-0.25, 0.65),
        xy_high=(0.25, 0.95),
    ),
    "handle-pull-v3": TaskSpec(
        root_body="box",
        joint="",  # MetaWorld's handle slide has no name: `joint_index` finds it
        part=("site", "handleRight"),
        part_offset=(0.0, 0.0, 0.0),
        rule="z",
        radius=0.05,
        mw_low=(-0.1, 0.8, -0.001),
        mw_high=(0.1, 0.9, 0.001),
        xy_low=(-0.3, 0.7),
        xy_high=(0.3, 1.0),
    ),
}


def get_task(task: str) -> TaskSpec:
    """The spec of `task` (LeRobot's spelling, an optional `metaworld-` prefix allowed)."""
    name = task.removeprefix("metaworld-")
    if name not in TASKS:
        raise ValueError(
            f"task={task!r} is not supported by metaworld_pointcloud; choose one of {sorted(TASKS)}."
        )
    return TASKS[name]


def validate_placement(
    task: str, object_xy: tuple[float, float] | list[float] | None, object_yaw_deg: float | None
) -> None:
    """Raise a ValueError naming the knob when `object_xy` or `object_yaw_deg` is outside what the arm reaches."""
    spec = get_task(task)
    if object_xy is not None:
        xy = np.asarray(object_xy, dtype=np.float64)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise ValueError(f"object_xy must be two finite numbers [x, y] in metres, got {object_xy!r}.")
        if np.any(xy < spec.xy_low) or np.any(xy > spec.xy_high):
            raise ValueError(
                f"object_xy={list(map(float, xy))} is outside the range the arm reaches for {task}: x in "
                f"[{spec.xy_low[0]}, {spec.xy_high[0]}], y in [{spec.xy_low[1]}, {spec.xy_high[1]}] m "
                f"(MetaWorld's own range: x in [{spec.mw_low[0]}, {spec.mw_high[0]}], y in "
                f"[{spec.mw_low[1]}, {spec.mw_high[1]}])."
            )
    if object_yaw_deg is not None and not (
        np.isfinite(object_yaw_deg) and YAW_RANGE_DEG[0] <= object_yaw_deg <= YAW_RANGE_DEG[1]
    ):
        raise ValueError(
            f"object_yaw_deg={object_yaw_deg!r} must lie in [{YAW_RANGE_DEG[0]}, {YAW_RANGE_DEG[1]}] deg."
        )


def success_from_part(
    spec: TaskSpec, part_world: np.ndarray, root_pos: np.ndarray, root_mat: np.ndarray, target: np.ndarray
) -> bool:
    """MetaWorld's success check of the task, made in the object's own frame.

    MetaWorld compares a point of the moving part with a target it computes from the unturned object's position
    (`_target_pos`); both are in world coordinates, so a turned object would be judged wrongly. Here the part's
    point is first carried into the unturned object's frame, `root + R^T (p - root)`, and the offset is added
    there. The point is rigidly attached to the joint's child body, so the result depends on the joint alone.

    Args:
        part_world: (3,) the part's point (`TaskSpec.part`) in the world [m].
        root_pos, root_mat: (3,), (3, 3) position and rotation of `TaskSpec.root_body`.
        target: (3,) MetaWorld's `_target_pos` of this episode [m].
    """
    return success_error(spec, part_world, root_pos, root_mat, target) <= spec.radius


def success_error(
    spec: TaskSpec, part_world: np.ndarray, root_pos: np.ndarray, root_mat: np.ndarray, target: np.ndarray
) -> float:
    """The distance [m] that `success_from_part` compares with `spec.radius`: |x| or |z| of the part's offset
    from the target (rules "x", "z") or its norm, in the unturned object's frame (arguments as there)."""
    local = root_pos + root_mat.T @ (np.asarray(part_world) - root_pos) + np.asarray(spec.part_offset)
    error = local - np.asarray(target)
    if spec.rule == "x":
        return float(abs(error[0]))
    if spec.rule == "z":
        return float(abs(error[2]))
    return float(np.linalg.norm(error))
