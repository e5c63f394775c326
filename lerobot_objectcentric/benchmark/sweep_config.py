"""The settings of `lerobot-door-sweep`: the cells of each swept axis, the grids and the command's arguments.

Shared by the sweep's runner (`sweep`) and its figures (`sweep_report`), which both import it, so neither
imports the other.

On MetaWorld (`--env.type=metaworld_pointcloud`) the one axis is the object's placement, per task: `object_xy`
over the range the arm reaches (`tasks.TaskSpec.xy_low` / `xy_high`, wider than MetaWorld's own) and
`object_yaw_deg` within +-30 deg (`METAWORLD_GRIDS`), each task's cells from its own range.
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
from lerobot.envs.configs import EnvConfig

from gym_door import variations as v
from gym_door.env import DoorEnv as GymDoorEnv
from gym_door.start_pose import rotation_z
from lerobot_objectcentric.benchmark.config import (
    METAWORLD_ROBOT,
    METHODS,
    PRESETS,
    UNSUPPORTED_METHODS,
    BenchmarkConfig,
)
from lerobot_objectcentric.env_args import changed_knobs, env_flag, knob_folder_part
from lerobot_objectcentric.env_config import DoorEnv
from lerobot_objectcentric.metaworld import tasks as metaworld_tasks
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig

DEFAULT_POLICIES = ["objectcentric_act", "objectcentric_act_base_frame", "act", "dp3"]
# Knobs the sweep sets itself: the variation its cells start from, and each method's observation type
# (MetaWorld: the task, one map per task).
_SET_BY_THE_SWEEP = ("features", "features_map", "obs_type", "variation")
_SET_BY_THE_SWEEP_METAWORLD = ("features", "features_map", "obs_type", "task")


@dataclass(frozen=True)
class Cell:
    """One evaluated setting: `name` (folder), its coordinates on the axis, and the setting as `DoorEnv`
    keyword arguments (checked before an evaluation is launched, passed to it as `--env.*` flags)."""

    name: str
    coords: dict[str, float]
    env_kwargs: tuple[tuple[str, object], ...]

    @property
    def env_args(self) -> tuple[str, ...]:
        return tuple(env_flag(key, value) for key, value in self.env_kwargs)


def _fmt(value: float) -> str:
    return f"{value:+.3f}".rstrip("0").rstrip(".")


def placement_cells(x: list[float], y: list[float], yaw: list[float]) -> list[Cell]:
    """Door placements `door_xy` = (x, y) [m], `door_yaw_deg` = yaw [deg], every combination."""
    return [
        Cell(
            f"x{_fmt(xi)}_y{_fmt(yi)}_yaw{_fmt(ti)}",
            {"x": xi, "y": yi, "yaw_deg": ti},
            (("door_xy", (xi, yi)), ("door_yaw_deg", ti)),
        )
        for ti in yaw
        for xi in x
        for yi in y
    ]


def door_scale_cells(scales: list[float]) -> list[Cell]:
    """The door resized by `door_scale` at the training placement (variation 1)."""
    return [Cell(f"scale{_fmt(s)}", {"door_scale": s}, (("door_scale", s),)) for s in scales]


def camera_arc_position(angle_deg: float) -> np.ndarray:
    """The default camera turned by `angle_deg` about the vertical through its look-at point [m] (3,)."""
    lookat, xyz = np.asarray(v.DEFAULT_CAMERA_LOOKAT), np.asarray(v.DEFAULT_CAMERA_XYZ)
    return lookat + rotation_z(np.deg2rad(angle_deg)) @ (xyz - lookat)


def camera_arc_cells(angles_deg: list[float]) -> list[Cell]:
    """The camera moved along a horizontal arc around the door (same height and look-at point)."""
    cells = []
    for angle in angles_deg:
        xyz = np.round(camera_arc_position(angle), 4)
        v.validate_camera(xyz, v.DEFAULT_CAMERA_LOOKAT)
        cells.append(
            Cell(
                f"arc{_fmt(angle)}",
                {"angle_deg": angle},
                (("camera_xyz", tuple(xyz.tolist())),),
            )
        )
    return cells


@dataclass(frozen=True)
class Grid:
    """The values swept on each axis and the episodes per cell."""

    x: tuple[float, ...]
    y: tuple[float, ...]
    yaw: tuple[float, ...]
    scales: tuple[float, ...]
    camera_angles: tuple[float, ...]
    episodes: int


GRIDS = {
    # ~1 h per method on a 2-core CPU (55 cells x 10 episodes).
    "cpu": Grid(
        x=(0.45, 0.55, 0.65), y=(-0.3, -0.15, 0.0, 0.15, 0.3), yaw=(-30.0, 0.0, 30.0),
        scales=(0.8, 0.9, 1.0, 1.1, 1.2), camera_angles=(-30.0, -15.0, 0.0, 15.0, 30.0), episodes=10,
    ),
    "fine": Grid(
        x=(0.45, 0.5, 0.55, 0.6, 0.65), y=tuple(np.round(np.linspace(-0.3, 0.3, 9), 3)),
        yaw=(-30.0, -15.0, 0.0, 15.0, 30.0), scales=tuple(np.round(np.linspace(0.8, 1.2, 9), 3)),
        camera_angles=tuple(np.linspace(-40.0, 40.0, 9)), episodes=20,
    ),
    # For tests: one cell per axis, one short episode.
    "tiny": Grid(x=(0.55,), y=(0.1,), yaw=(10.0,), scales=(0.9,), camera_angles=(10.0,), episodes=1),
}  # fmt: skip

# One entry per swept axis: the cells of a grid on it. A new axis is one more entry.
AXES: dict[str, Callable[[Grid], list[Cell]]] = {
    "placement": lambda g: placement_cells(list(g.x), list(g.y), list(g.yaw)),
    "door_scale": lambda g: door_scale_cells(list(g.scales)),
    "camera_arc": lambda g: camera_arc_cells(list(g.camera_angles)),
}


@dataclass(frozen=True)
class MetaworldGrid:
    """The placements swept per MetaWorld task: `object_xy` at these fractions of the task's reach range
    (0 = `xy_low`, 1 = `xy_high`), every `object_yaw_deg` of `yaw`, and the episodes per cell."""

    x_fractions: tuple[float, ...]
    y_fractions: tuple[float, ...]
    yaw: tuple[float, ...]
    episodes: int

    def axis_values(self, task: str) -> dict[str, tuple[float, ...]]:
        """The task's swept `x`, `y` [m] and `yaw` [deg]."""
        spec = metaworld_tasks.get_task(task)
        x, y = (
            tuple(round(float(lo + f * (hi - lo)), 3) for f in fractions)
            for lo, hi, fractions in (
                (spec.xy_low[0], spec.xy_high[0], self.x_fractions),
                (spec.xy_low[1], spec.xy_high[1], self.y_fractions),
            )
        )
        return {"x": x, "y": y, "yaw": self.yaw}


_YAW_5 = (-30.0, -15.0, 0.0, 15.0, 30.0)
METAWORLD_GRIDS = {
    # 3 x 3 positions x 3 turns = 27 cells per task and method, 10 episodes each (the range's corners, edges'
    # middles and centre).
    "cpu": MetaworldGrid(
        x_fractions=(0.0, 0.5, 1.0), y_fractions=(0.0, 0.5, 1.0), yaw=(-30.0, 0.0, 30.0), episodes=10
    ),
    "fine": MetaworldGrid(
        x_fractions=(0.0, 0.25, 0.5, 0.75, 1.0), y_fractions=(0.0, 0.25, 0.5, 0.75, 1.0), yaw=_YAW_5, episodes=20
    ),
    # For tests: one cell, one short episode.
    "tiny": MetaworldGrid(x_fractions=(0.25,), y_fractions=(0.5,), yaw=(10.0,), episodes=1),
}  # fmt: skip


def object_placement_cells(task: str, grid: MetaworldGrid) -> list[Cell]:
    """The placements `object_xy` = (x, y) [m], `object_yaw_deg` = yaw [deg] of one task, every combination;
    `coords` also says whether (x, y) lies in MetaWorld's own range (`in_metaworld_range`)."""
    spec, values = metaworld_tasks.get_task(task), grid.axis_values(task)
    low, high = spec.mw_low[:2], spec.mw_high[:2]
    return [
        Cell(
            f"x{_fmt(xi)}_y{_fmt(yi)}_yaw{_fmt(ti)}",
            {"x": xi, "y": yi, "yaw_deg": ti, "in_metaworld_range": bool(
                low[0] <= xi <= high[0] and low[1] <= yi <= high[1])},
            (("object_xy", (xi, yi)), ("object_yaw_deg", ti)),
        )
        for ti in values["yaw"]
        for xi in values["x"]
        for yi in values["y"]
    ]  # fmt: skip


@cache
def _defaults(env_class: type[EnvConfig]) -> EnvConfig:
    return env_class()


@dataclass
class SweepConfig:
    """Arguments of `lerobot-door-sweep`: the base env as `--env.<knob>`, as in `lerobot-eval`
    (`--env.type=door --env.robot=ur5e`), the door's knobs also spelt plainly (`--robot=ur5e`).

    Args:
        env: The base setting of every cell (`--env.type=door`, or `--env.type=metaworld_pointcloud`): each
            knob set to other than the env's default is passed to every cell's `lerobot-eval`, under the
            cell's own knobs (a placement cell sets `door_xy` and `door_yaw_deg`, on MetaWorld `object_xy` and
            `object_yaw_deg`; a door-scale cell `door_scale`, a camera cell `camera_xyz`), e.g.
            `--env.robot=ur5e` evaluates the Panda-trained checkpoints on the UR5e. The door's cells start
            from `--env.variation` (default 1, the training placement); `obs_type` is each method's, and on
            MetaWorld `task` is `tasks`'.
        benchmark_dir: Results folder of `lerobot-door-benchmark`; its `train/<method>/seed<S>` checkpoints
            (MetaWorld: `<task>/train/<method>/seed<S>`) are evaluated. Default `outputs/benchmark/cpu`
            (MetaWorld: `outputs/benchmark/metaworld_cpu`).
        preset: The benchmark's preset (its evaluation device, parallel envs, threads and episode length;
            `--env.episode_length` overrides the latter).
        grid: "cpu" (about an hour per method here on the door), "fine" (bigger machines) or "tiny" (tests);
            MetaWorld's are `METAWORLD_GRIDS`.
        policies: Methods to sweep (names as in the benchmark).
        seed: Training seed whose checkpoints are swept.
        axes: Which of "placement", "door_scale", "camera_arc" (MetaWorld: "placement" only).
        tasks: MetaWorld tasks to map (default the five), one placement map per task and method.
        episodes: Episodes per cell; default the grid's.
        output_dir: Default `<benchmark_dir>/sweep/<grid>`, with `_<robot>` appended on another arm than the
            Panda and `_<knob>-<value>` for each other knob of the base env set.
        report_only: Run nothing; write `sweep.json` and the figures from the cells already on disk.
        local_jobs: Cells evaluated side by side; default the preset's (cpu: 2).
    """

    env: EnvConfig = field(default_factory=DoorEnv)
    benchmark_dir: str | None = None
    preset: str = "cpu"
    grid: str = "cpu"
    policies: list[str] = field(default_factory=lambda: list(DEFAULT_POLICIES))
    seed: int = 0
    axes: list[str] | None = None
    tasks: list[str] | None = None
    episodes: int | None = None
    output_dir: str | None = None
    report_only: bool = False
    local_jobs: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.env, DoorEnv | MetaworldPointcloudEnvConfig):
            raise ValueError(
                "env must be the door env (--env.type=door) or MetaWorld (--env.type=metaworld_pointcloud), "
                f"got --env.type={self.env.type!r}"
            )
        if self.env.obs_type != _defaults(type(self.env)).obs_type:
            raise ValueError(
                f"env.obs_type is each method's in a sweep; leave it unset, got {self.env.obs_type!r}"
            )
        grids, axes = (METAWORLD_GRIDS, ["placement"]) if self.metaworld else (GRIDS, list(AXES))
        if self.grid not in grids:
            raise ValueError(f"grid must be one of {sorted(grids)}, got {self.grid!r}")
        if self.preset not in PRESETS:
            raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {self.preset!r}")
        unknown = sorted(set(self.policies) - set(METHODS))
        if unknown or not self.policies:
            raise ValueError(f"policies must be a non-empty subset of {sorted(METHODS)}, got {self.policies}")
        for name in self.policies:
            if name in UNSUPPORTED_METHODS.get(self.env.type, {}):
                reason = UNSUPPORTED_METHODS[self.env.type][name]
                raise ValueError(f"{name} does not run on --env.type={self.env.type}: {reason}")
        self.axes = list(axes) if self.axes is None else self.axes
        if not self.axes or not set(self.axes) <= set(axes):
            raise ValueError(f"axes must be a non-empty subset of {axes}, got {self.axes}")
        if self.episodes is not None and self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")
        if self.benchmark_dir is None:
            self.benchmark_dir = (
                "outputs/benchmark/metaworld_cpu" if self.metaworld else "outputs/benchmark/cpu"
            )
        if not self.metaworld:
            if self.tasks is not None:
                raise ValueError("tasks are MetaWorld's (--env.type=metaworld_pointcloud)")
            return
        if self.env.task != _defaults(type(self.env)).task:
            raise ValueError(
                f"env.task: the sweep maps each of --tasks; leave it unset, got {self.env.task!r}"
            )
        choices = list(metaworld_tasks.TASKS)
        self.tasks = list(choices) if self.tasks is None else self.tasks
        if not self.tasks or not set(self.tasks) <= set(choices) or len(set(self.tasks)) < len(self.tasks):
            raise ValueError(f"tasks must be a non-empty subset of {choices} (each once), got {self.tasks}")

    @property
    def metaworld(self) -> bool:
        return isinstance(self.env, MetaworldPointcloudEnvConfig)

    @property
    def robot(self) -> str:
        """The arm the cells are evaluated with."""
        return METAWORLD_ROBOT if self.metaworld else self.env.robot

    @property
    def base_knobs(self) -> dict[str, object]:
        """The knobs of `env` set to other than the env's defaults, in the env config's order."""
        return changed_knobs(
            self.env, skip=_SET_BY_THE_SWEEP_METAWORLD if self.metaworld else _SET_BY_THE_SWEEP
        )

    @property
    def out(self) -> Path:
        knobs = self.base_knobs
        parts = [self.grid]
        if "robot" in knobs:  # `<grid>_<robot>`: the folders of the sweeps made before the other knobs
            parts.append(str(knobs.pop("robot")))
        parts += [knob_folder_part(key, value) for key, value in knobs.items()]
        return Path(self.output_dir or Path(self.benchmark_dir) / "sweep" / "_".join(parts))

    @property
    def n_episodes(self) -> int:
        return self.episodes or (METAWORLD_GRIDS if self.metaworld else GRIDS)[self.grid].episodes

    @property
    def task_list(self) -> list[str | None]:
        """The MetaWorld tasks, or the door's one world (None)."""
        return list(self.tasks) if self.metaworld else [None]

    def benchmark(self) -> BenchmarkConfig:
        return BenchmarkConfig(
            preset=self.preset,
            output_dir=self.benchmark_dir,
            policies=self.policies,
            local_jobs=self.local_jobs,
            **({"env": MetaworldPointcloudEnvConfig(), "tasks": self.tasks} if self.metaworld else {}),
        )

    def cell_dir(self, method: str, axis: str, cell: Cell, task: str | None = None) -> Path:
        """`eval/<method>/seed<S>/[<task>/]<axis>/<cell>`."""
        seed_dir = self.out / "eval" / method / f"seed{self.seed}"
        return (seed_dir / task if task else seed_dir) / axis / cell.name


def cells(cfg: SweepConfig, task: str | None = None) -> dict[str, list[Cell]]:
    """The cells of every selected axis, in the axis table's order (MetaWorld: `task`'s placements)."""
    if cfg.metaworld:
        return {"placement": object_placement_cells(task, METAWORLD_GRIDS[cfg.grid])}
    return {axis: AXES[axis](GRIDS[cfg.grid]) for axis in AXES if axis in cfg.axes}


def rejection(cfg: SweepConfig, cell: Cell, task: str | None = None) -> str | None:
    """Why the env refuses the cell's setting on the sweep's base env (its `ValueError`), or None when it
    accepts it (MetaWorld: the placement checked against `task`'s range)."""
    if cfg.metaworld:
        kwargs = dict(cell.env_kwargs)
        try:
            metaworld_tasks.validate_placement(task, kwargs["object_xy"], kwargs["object_yaw_deg"])
        except ValueError as error:
            return str(error)
        return None
    kwargs = {**cfg.env.scene_kwargs(), "obs_type": "state", **dict(cell.env_kwargs)}
    return _rejection(tuple(sorted(kwargs.items())))


@cache
def _rejection(env_kwargs: tuple[tuple[str, object], ...]) -> str | None:
    try:
        GymDoorEnv(**dict(env_kwargs)).close()
    except ValueError as error:
        return str(error)
    return None
