"""`lerobot-door-sweep`: where each method works, as maps over door placements, door sizes and camera views.

Evaluates the checkpoints of a `lerobot-door-benchmark` results folder with `lerobot-eval` on a grid of
settings inside the env's knob ranges: door placements (x, y, yaw), door scales at the training placement,
and the camera moved along an arc around the door. Each cell is one `lerobot-eval` run (a benchmark job:
finished cells are reused, so an interrupted sweep resumes), and `sweep_report` draws the maps.

    lerobot-door-sweep --benchmark_dir=outputs/benchmark/cpu --grid=cpu
    lerobot-door-sweep --benchmark_dir=... --grid=fine --policies=[objectcentric_act] --episodes=40
    lerobot-door-sweep --benchmark_dir=outputs/benchmark/cpu --robot=ur5e   # Panda-trained, on the UR5e

Layout of `output_dir` (default `<benchmark_dir>/sweep/<grid>`, `<benchmark_dir>/sweep/<grid>_<robot>` on
another arm than the Panda): `eval/<method>/seed<S>/<axis>/<cell>/`,
`logs/`, `commands.jsonl`, `sweep.json` (every cell's success), `placement_map_<method>.png`,
`door_scale.png`, `camera_arc.png`. A cell whose setting the env rejects (a door placed through the arm, in
the corner of the knob ranges nearest the robot) is not evaluated; `sweep.json` gives the reason.
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import draccus
import numpy as np
from lerobot.utils.utils import init_logging

from gym_door import variations as v
from gym_door.env import DoorEnv
from gym_door.robots import ROBOTS
from gym_door.start_pose import rotation_z
from lerobot_objectcentric.benchmark.config import METHODS, PRESETS, TRAIN_ROBOT, BenchmarkConfig, job_env
from lerobot_objectcentric.benchmark.jobs import Job, eval_job
from lerobot_objectcentric.benchmark.launchers import LocalLauncher
from lerobot_objectcentric.benchmark.run import EVAL_SEED

DEFAULT_POLICIES = ["objectcentric_act", "objectcentric_act_base_frame", "act", "dp3"]


@dataclass(frozen=True)
class Cell:
    """One evaluated setting: `name` (folder), its coordinates on the axis, and the setting as `DoorEnv`
    keyword arguments (checked before an evaluation is launched, passed to it as `--env.*` flags)."""

    name: str
    coords: dict[str, float]
    env_kwargs: tuple[tuple[str, object], ...]

    @property
    def env_args(self) -> tuple[str, ...]:
        def flag(value: object) -> str:
            return f"[{','.join(map(str, value))}]" if isinstance(value, tuple) else str(value)

        return tuple(f"--env.{key}={flag(value)}" for key, value in self.env_kwargs)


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


@dataclass
class SweepConfig:
    """Arguments of `lerobot-door-sweep`.

    Args:
        benchmark_dir: Results folder of `lerobot-door-benchmark`; its `train/<method>/seed<S>` checkpoints
            are evaluated.
        preset: The benchmark's preset (its evaluation device, parallel envs, threads and episode length).
        grid: "cpu" (about an hour per method here), "fine" (bigger machines) or "tiny" (tests).
        policies: Methods to sweep (names as in the benchmark).
        seed: Training seed whose checkpoints are swept.
        robot: Arm the cells are evaluated with (`--env.robot`); the checkpoints are trained on the Panda.
        axes: Which of "placement", "door_scale", "camera_arc".
        episodes: Episodes per cell; default the grid's.
        output_dir: Default `<benchmark_dir>/sweep/<grid>`, with `_<robot>` appended on another arm.
        report_only: Run nothing; write `sweep.json` and the figures from the cells already on disk.
        local_jobs: Cells evaluated side by side; default the preset's (cpu: 2).
    """

    benchmark_dir: str = "outputs/benchmark/cpu"
    preset: str = "cpu"
    grid: str = "cpu"
    policies: list[str] = field(default_factory=lambda: list(DEFAULT_POLICIES))
    seed: int = 0
    robot: str = TRAIN_ROBOT
    axes: list[str] = field(default_factory=lambda: list(AXES))
    episodes: int | None = None
    output_dir: str | None = None
    report_only: bool = False
    local_jobs: int | None = None

    def __post_init__(self) -> None:
        if self.grid not in GRIDS:
            raise ValueError(f"grid must be one of {sorted(GRIDS)}, got {self.grid!r}")
        if self.preset not in PRESETS:
            raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {self.preset!r}")
        unknown = sorted(set(self.policies) - set(METHODS))
        if unknown or not self.policies:
            raise ValueError(f"policies must be a non-empty subset of {sorted(METHODS)}, got {self.policies}")
        if not self.axes or not set(self.axes) <= set(AXES):
            raise ValueError(f"axes must be a non-empty subset of {list(AXES)}, got {self.axes}")
        if self.robot not in ROBOTS:
            raise ValueError(f"robot must be one of {sorted(ROBOTS)}, got {self.robot!r}")
        if self.episodes is not None and self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")

    @property
    def out(self) -> Path:
        name = self.grid if self.robot == TRAIN_ROBOT else f"{self.grid}_{self.robot}"
        return Path(self.output_dir or Path(self.benchmark_dir) / "sweep" / name)

    @property
    def n_episodes(self) -> int:
        return self.episodes or GRIDS[self.grid].episodes

    def benchmark(self) -> BenchmarkConfig:
        return BenchmarkConfig(
            preset=self.preset,
            output_dir=self.benchmark_dir,
            policies=self.policies,
            local_jobs=self.local_jobs,
        )

    def cell_dir(self, method: str, axis: str, cell: Cell) -> Path:
        return self.out / "eval" / method / f"seed{self.seed}" / axis / cell.name


def cells(cfg: SweepConfig) -> dict[str, list[Cell]]:
    """The cells of every selected axis, in the axis table's order."""
    return {axis: AXES[axis](GRIDS[cfg.grid]) for axis in AXES if axis in cfg.axes}


def rejection(robot: str, cell: Cell) -> str | None:
    """Why `DoorEnv` refuses the cell's setting on `robot` (its `ValueError`), or None when it accepts it."""
    return _rejection(robot, cell.env_kwargs)


@cache
def _rejection(robot: str, env_kwargs: tuple[tuple[str, object], ...]) -> str | None:
    try:
        DoorEnv(obs_type="state", robot=robot, **dict(env_kwargs)).close()
    except ValueError as error:
        return str(error)
    return None


def plan(cfg: SweepConfig) -> list[Job]:
    """One `lerobot-eval` job per (method, axis, cell), method by method."""
    bench, settings = cfg.benchmark(), PRESETS[cfg.preset]
    length = (
        []
        if settings.eval_episode_length is None
        else [f"--env.episode_length={settings.eval_episode_length}"]
    )
    arm = [] if cfg.robot == TRAIN_ROBOT else [f"--env.robot={cfg.robot}"]
    jobs = []
    for name in cfg.policies:
        method = METHODS[name]
        train_dir = bench.train_dir(method, cfg.seed)
        for axis, axis_cells in cells(cfg).items():
            for cell in axis_cells:
                if rejection(cfg.robot, cell) is not None:
                    continue
                args = [
                    "--env.type=door",
                    "--env.variation=1",
                    *arm,
                    f"--env.obs_type={method.obs_type}",
                    *length,
                    *cell.env_args,
                    f"--eval.n_episodes={cfg.n_episodes}",
                    f"--eval.batch_size={settings.eval_batch_size}",
                    f"--seed={EVAL_SEED}",
                    f"--policy.device={bench.device_name()}",
                    *method.eval_args,
                ]
                job_name = f"sweep {name} seed {cfg.seed} {axis} {cell.name}"
                jobs.append(
                    eval_job(job_name, f"sweep/{name}", cfg.cell_dir(name, axis, cell), train_dir, args)
                )
    return jobs


def run(cfg: SweepConfig) -> dict:
    """Run (or resume) the sweep and write `sweep.json` and the figures; return the results."""
    from lerobot_objectcentric.benchmark import sweep_report

    cfg.out.mkdir(parents=True, exist_ok=True)
    if not cfg.report_only:
        launcher = LocalLauncher(cfg.benchmark().jobs_at_a_time())
        launcher.run(plan(cfg), cfg.out, job_env(PRESETS[cfg.preset]))
    results = sweep_report.write(cfg)
    print(f"Sweep results in {cfg.out.resolve()}")
    return results


def main() -> None:
    init_logging()
    run(draccus.parse(SweepConfig))


if __name__ == "__main__":
    main()
