"""Presets, methods and arguments of `lerobot-door-benchmark` (see `run` for what it runs).

Two env types: the door (`--env.type=door`, the default; the table's columns are door variations, one set of
demos and one training per method and seed) and MetaWorld (`--env.type=metaworld_pointcloud`; the columns are
MetaWorld tasks, each with its own demos, trainings and evaluation in its own folder `<output_dir>/<task>/`).
"""

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import torch
from lerobot.envs.configs import EnvConfig

from gym_door.robots import ROBOTS
from lerobot_objectcentric.benchmark.launchers import LAUNCHERS, SlurmConfig
from lerobot_objectcentric.benchmark.paths import CONFIG_DIR
from lerobot_objectcentric.env_args import changed_knobs, env_flag, knob_folder_part
from lerobot_objectcentric.env_config import DoorEnv
from lerobot_objectcentric.metaworld import tasks as metaworld_tasks
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig
from lerobot_objectcentric.precision import has_native_bfloat16

# The arm of the demonstrations (`lerobot-door-record`'s default): every method trains on it.
TRAIN_ROBOT = "panda"
METAWORLD = "metaworld_pointcloud"
ENV_TYPES = ("door", METAWORLD)
METAWORLD_ROBOT = "sawyer"  # MetaWorld's one arm
# Door knobs the benchmark sets itself, with the argument that sets each instead of `--env.<knob>`.
SET_BY_THE_BENCHMARK = {
    "variation": "--variations (demos are recorded on variation 1)",
    "obs_type": "each method's (methods' obs_type)",
    "robot": "--eval_robots (every method trains on the Panda)",
    "episode_length": "the preset's (episode_length, eval_episode_length)",
}
# MetaWorld knobs the benchmark sets itself.
SET_BY_THE_BENCHMARK_METAWORLD = {
    "task": "--tasks (each task its own demos, trainings and evaluations)",
    "obs_type": "each method's (methods' obs_type)",
    "episode_length": "the preset's (episode_length, eval_episode_length)",
}
# Fields the door env derives from its knobs (never passed as flags).
_DERIVED = ("features", "features_map")


@dataclass(frozen=True)
class Preset:
    """Sizes of one benchmark scale.

    Args:
        configs: Config-file suffix: method `m` trains with `configs/<m.policy>_<configs>.json`.
        num_demos: Demonstrations of variation 1 (paper: 40).
        eval_episodes: Evaluation episodes per variation per seed (paper: 40).
        seeds: Training seeds (paper: 0, 1, 2).
        device: Torch device for training and evaluation.
        eval_batch_size: Environments run in parallel by `lerobot-eval`.
        record_workers: Simulation processes of `lerobot-door-record`.
        episode_length: Control steps per recorded episode, None = the env's default (paper: T = 180).
        eval_episode_length: Control steps per evaluation episode, None = the env's default.
        train_overrides: Extra `lerobot-train` flags (the `tiny` preset's few steps).
        val_demos: Held-out demonstrations (recorded with other seeds) for the validation curves; 0 = none.
        threads: `OMP_NUM_THREADS` of every subprocess unless already set, None = the libraries' default.
            On 2 cores, 2 torch threads next to the data-loader or env workers oversubscribe the CPU and
            OpenMP's waiting makes a training step 5-10x slower than with 1 thread (measured: DP3 cpu
            preset 6.4 s vs 0.56 s per batch of 16, ACT 9.2 s vs 1.6 s).
        local_jobs: Jobs the local launcher runs at a time. With 1 thread per job, 2 on 2 cores: two ACT
            trainings side by side took 1.40 s per update each against 1.19 s alone (1.7x the throughput).
    """

    configs: str
    num_demos: int
    eval_episodes: int
    seeds: tuple[int, ...]
    device: str
    eval_batch_size: int
    record_workers: int
    episode_length: int | None = None
    eval_episode_length: int | None = None
    train_overrides: tuple[str, ...] = ()
    val_demos: int = 3
    threads: int | None = None
    local_jobs: int = 1


def job_env(preset: Preset) -> dict[str, str]:
    """Environment variables the benchmark's subprocesses get on top of the caller's: headless rendering,
    and the preset's thread count unless the caller set one."""
    env = {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    if preset.threads is not None:
        env["OMP_NUM_THREADS"] = os.environ.get("OMP_NUM_THREADS", str(preset.threads))
    return env


PRESETS = {
    "cpu": Preset(
        "cpu", 40, 20, (0, 1, 2), "cpu", eval_batch_size=2, record_workers=2, threads=1, local_jobs=2
    ),
    "paper": Preset("paper", 40, 40, (0, 1, 2), "cuda", eval_batch_size=8, record_workers=8),
    # For tests: the cpu configs for a few steps, one short episode per variation.
    "tiny": Preset(
        "cpu", 2, 1, (0,), "cpu", 1, 1, episode_length=60, eval_episode_length=15,
        train_overrides=("--steps=2", "--save_freq=2", "--log_freq=1", "--batch_size=2", "--num_workers=0"),
        val_demos=1, threads=1, local_jobs=2,
    ),
}  # fmt: skip

# Preset fields that differ on another env type than the door's (the door's presets are those above).
ENV_PRESETS: dict[str, dict[str, dict]] = {
    METAWORLD: {
        # MetaWorld's standard protocol: 50 evaluation episodes per task, run one env at a time here.
        "cpu": {"eval_episodes": 50, "eval_batch_size": 1},
        "paper": {"eval_episodes": 50},
        # The scripted policies take 53-125 steps and the recorder ends an episode 10 steps after success:
        # the env's own limit (500) for the demos; the evaluation episode stays short.
        "tiny": {"episode_length": None},
    },
}


@dataclass(frozen=True)
class Method:
    """One row of the table.

    Args:
        name: Identifier (`--policies`, folder names).
        label: Row label in the table and figure.
        policy: Config file stem in `configs/`.
        train_args: Extra `lerobot-train` flags.
        eval_args: Extra `lerobot-eval` flags.
        obs_type: `--env.obs_type` at evaluation: "clouds" skips the colour render the policy does not use,
            and such a method trains on the demos without their cameras (`jobs.camera_free_copy_job`).
        trained_as: Evaluate the checkpoints of this other method instead of training (inference-only
            ablations: `objectcentric_act` always trains its frame on the labelled contact point).
    """

    name: str
    label: str
    policy: str
    train_args: tuple[str, ...] = ()
    eval_args: tuple[str, ...] = ()
    obs_type: str = "clouds"
    trained_as: str | None = None


METHODS = {
    m.name: m
    for m in (
        Method("act", "ACT (RGB-D; ResNet18 from scratch)", "act", obs_type="full"),
        Method("dp3", "DP3 (scene cloud)", "dp3"),
        Method("objectcentric_act", "Ours (object-centric)", "objectcentric_act"),
        Method(
            "objectcentric_act_base_frame",
            "Ours, base frame (ablation)",
            "objectcentric_act",
            # Without the frame p* is unused, so its PointNet keeps the paper's (no votes, no augmentation).
            train_args=(
                "--policy.use_object_frame=false",
                "--policy.contact_votes=false",
                "--policy.door_cut_probability=0",
                "--policy.occlusion_probability=0",
                "--policy.sparse_cloud_probability=0",
            ),
        ),
        Method(
            "objectcentric_act_oracle_contact",
            "Ours, oracle contact (ablation)",
            "objectcentric_act",
            eval_args=("--policy.contact_source=oracle", "--env.obs_contact_label=true"),
            trained_as="objectcentric_act",
        ),
    )
}

# Extra `lerobot-train` flags per env type and method. On MetaWorld ours fits its frame with the general
# object rule (docs/metaworld.md, *Object frame*), as the measured runs were trained; the base-frame ablation
# uses no frame, and act and dp3 have none.
ENV_TRAIN_ARGS: dict[str, dict[str, tuple[str, ...]]] = {
    METAWORLD: {"objectcentric_act": ("--policy.object_frame=object",)},
}
# Methods an env type cannot run, and why.
UNSUPPORTED_METHODS: dict[str, dict[str, str]] = {
    METAWORLD: {
        "objectcentric_act_oracle_contact": "its oracle contact needs --env.obs_contact_label, a door env knob",
    },
}


@dataclass
class BenchmarkConfig:
    """Arguments of `lerobot-door-benchmark`.

    Args:
        preset: "cpu" (this 2-core machine, a few hours), "paper" (the paper's scale, for a GPU) or "tiny".
            On MetaWorld a preset evaluates 50 episodes per task (`ENV_PRESETS`).
        output_dir: Results folder; defaults to `outputs/benchmark/<preset>` (MetaWorld:
            `outputs/benchmark/metaworld_<preset>`). Rerunning reuses its content.
        policies: Methods to run (default all the env type runs): act, dp3, objectcentric_act,
            objectcentric_act_base_frame, objectcentric_act_oracle_contact (the door's only).
        seeds: Training seeds; default the preset's.
        variations: Door variations to evaluate on (default 1-4); the door's only.
        tasks: MetaWorld tasks (`--env.type=metaworld_pointcloud`; default the five of `metaworld.tasks`): each
            gets its own demos, trainings and evaluation (MetaWorld's own placement randomisation), in
            `<output_dir>/<task>/`.
        eval_robots: Arms the checkpoints are evaluated with (`--env.robot`), e.g. `[panda,ur5e]`; every
            method trains on Panda demonstrations only, so another arm measures cross-embodiment transfer
            (same variations, seeds and episodes, no retraining). Must include panda (Table 4-1). MetaWorld
            has one arm, the Sawyer (the default there).
        device: Torch device; default the preset's.
        dataset_root: Use (or record into) this dataset instead of `<output_dir>/dataset`; on MetaWorld a
            folder of one dataset per task, `<dataset_root>/<task>`.
        config_dir: Folder of the `<policy>_<preset>.json` training configs.
        configs: Config-file suffix, default the preset's; e.g. `--preset=tiny --configs=paper` trains the
            paper-size networks for a few steps, to time their inference on this machine.
        measure_speed: Time every policy's inference side by side (`speed.json`).
        report_only: Run nothing; write the results folder from the evaluations already on disk, e.g. while
            a long benchmark still runs. Each row is over the seeds its method has finished.
        launcher: "local" (every job here, `local_jobs` at a time) or "slurm" (every job a Slurm job through
            submitit, independent jobs in parallel; needs the `[slurm]` extra). See `launchers`.
        local_jobs: Jobs the local launcher runs side by side (each after the jobs it needs); default the
            preset's (cpu and tiny: 2, paper: 1).
        train_gpus: GPUs per training; more than 1 trains with LeRobot's accelerate launch
            (`accelerate launch --multi_gpu --num_processes=N lerobot-train ...`).
        slurm: Resources of each Slurm job (`--slurm.partition`, `--slurm.gpus_per_job`,
            `--slurm.cpus_per_job`, `--slurm.time_min`).
        amp: Train every method with LeRobot's mixed precision (`--policy.use_amp=true`: bfloat16 autocast on
            a CPU, float16 on CUDA); the evaluations run in float32 (`--policy.use_amp=false`). Refused on a
            CPU without bfloat16 units (AMX or AVX-512 BF16), which emulates it far slower than float32. On
            the Intel Xeon (AMX) it trained ACT 1.5x and DP3 1.3x faster (docs/benchmark.md).
        env: The env every command uses (`--env.type=door`, the default, or `--env.type=metaworld_pointcloud`;
            `--env.<knob>`, as in `lerobot-eval`): each knob set to other than the env's default reaches the
            recorder (demos and held-out demos), every `lerobot-eval` and the speed measurement, so every
            method trains and is evaluated on the same setting, e.g. `--env.cloud_source=crop
            --env.depth_noise=realsense_d435` (ACT's depth image, DP3's scene cloud and our door cloud all from
            the noisy depth). The benchmark sets `variation`, `obs_type`, `robot` and `episode_length` itself
            (`SET_BY_THE_BENCHMARK`; MetaWorld: `task`, `obs_type`, `episode_length`).
    """

    preset: str = "cpu"
    output_dir: str | None = None
    policies: list[str] | None = None
    seeds: list[int] | None = None
    variations: list[int] | None = None
    tasks: list[str] | None = None
    eval_robots: list[str] | None = None
    device: str | None = None
    dataset_root: str | None = None
    config_dir: str = str(CONFIG_DIR)
    configs: str | None = None
    measure_speed: bool = True
    report_only: bool = False
    launcher: str = "local"
    local_jobs: int | None = None
    train_gpus: int = 1
    slurm: SlurmConfig = field(default_factory=SlurmConfig)
    amp: bool = False
    env: EnvConfig = field(default_factory=DoorEnv)

    def __post_init__(self) -> None:
        if not isinstance(self.env, DoorEnv | MetaworldPointcloudEnvConfig):
            raise ValueError(
                f"env must be the door env (--env.type=door) or MetaWorld (--env.type={METAWORLD}), got "
                f"--env.type={self.env.type!r}"
            )
        knobs = self.env_knobs
        for knob, instead in self._set_by_the_benchmark.items():
            if knob in knobs:
                raise ValueError(
                    f"env.{knob} is set by the benchmark ({instead}); leave --env.{knob} unset, got "
                    f"{getattr(self.env, knob)!r}"
                )
        if self.launcher not in LAUNCHERS:
            raise ValueError(f"launcher must be one of {list(LAUNCHERS)}, got {self.launcher!r}")
        if self.local_jobs is not None and self.local_jobs < 1:
            raise ValueError(f"local_jobs must be >= 1, got {self.local_jobs}")
        if self.train_gpus < 1:
            raise ValueError(f"train_gpus must be >= 1, got {self.train_gpus}")
        if self.preset not in PRESETS:
            raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {self.preset!r}")
        unsupported = UNSUPPORTED_METHODS.get(self.env.type, {})
        if self.policies is None:
            self.policies = [name for name in METHODS if name not in unsupported]
        unknown = sorted(set(self.policies) - set(METHODS))
        if unknown or not self.policies:
            raise ValueError(f"policies must be a non-empty subset of {sorted(METHODS)}, got {self.policies}")
        for name in self.policies:
            if name in unsupported:
                raise ValueError(f"{name} does not run on --env.type={self.env.type}: {unsupported[name]}")
        if self.metaworld:
            self._check_metaworld_axes()
        else:
            if self.tasks is not None:
                raise ValueError(f"tasks are MetaWorld's (--env.type={METAWORLD}); the door has --variations")
            self.variations = [1, 2, 3, 4] if self.variations is None else self.variations
            if not self.variations or not set(self.variations) <= {1, 2, 3, 4}:
                raise ValueError(
                    f"variations must be a non-empty subset of [1, 2, 3, 4], got {self.variations}"
                )
        if self.seeds is not None and not self.seeds:
            raise ValueError("seeds must not be empty")
        if self.amp and self.device_name() == "cpu" and not has_native_bfloat16(torch.device("cpu")):
            raise ValueError(
                "amp=true trains in bfloat16, which this CPU has no units for (AMX or AVX-512 BF16): PyTorch "
                "would emulate it, many times slower than float32. Leave amp=false here."
            )
        if self.eval_robots is None:
            self.eval_robots = [self.train_robot]
        if self.metaworld:
            if self.eval_robots != [METAWORLD_ROBOT]:
                raise ValueError(
                    f"eval_robots: MetaWorld has one arm, [{METAWORLD_ROBOT}]; got {self.eval_robots}"
                )
        elif TRAIN_ROBOT not in self.eval_robots or not set(self.eval_robots) <= set(ROBOTS):
            raise ValueError(
                f"eval_robots must be a subset of {sorted(ROBOTS)} that includes {TRAIN_ROBOT!r}, "
                f"got {self.eval_robots}"
            )

    def _check_metaworld_axes(self) -> None:
        if self.variations is not None:
            raise ValueError("variations are the door's; MetaWorld's columns are --tasks")
        choices = list(metaworld_tasks.TASKS)
        self.tasks = list(choices) if self.tasks is None else self.tasks
        if not self.tasks or not set(self.tasks) <= set(choices) or len(set(self.tasks)) < len(self.tasks):
            raise ValueError(f"tasks must be a non-empty subset of {choices} (each once), got {self.tasks}")
        # The env config checked the placement knobs against its own task's range only.
        for task in self.tasks:
            metaworld_tasks.validate_placement(task, self.env.object_xy, self.env.object_yaw_deg)

    @property
    def metaworld(self) -> bool:
        """Whether the env is MetaWorld's (`--env.type=metaworld_pointcloud`) rather than the door's."""
        return self.env.type == METAWORLD

    @property
    def _set_by_the_benchmark(self) -> dict[str, str]:
        return SET_BY_THE_BENCHMARK_METAWORLD if self.metaworld else SET_BY_THE_BENCHMARK

    @property
    def train_robot(self) -> str:
        """The arm of the demonstrations: the Panda in the door world, the Sawyer in MetaWorld."""
        return METAWORLD_ROBOT if self.metaworld else TRAIN_ROBOT

    @property
    def axis(self) -> str:
        """What the table's columns are: "variation" (the door) or "task" (MetaWorld)."""
        return "task" if self.metaworld else "variation"

    @property
    def columns(self) -> list:
        """The table's columns: the door variations or the MetaWorld tasks."""
        return list(self.tasks) if self.metaworld else list(self.variations)

    @property
    def demo_sets(self) -> list[str | None]:
        """One entry per set of demonstrations (each with its own trainings): the door's one (None), or each
        MetaWorld task."""
        return list(self.tasks) if self.metaworld else [None]

    def evaluated_on(self, task: str | None) -> list:
        """The columns the checkpoints trained on the demos of `task` are evaluated on."""
        return [task] if self.metaworld else list(self.variations)

    @property
    def settings(self) -> Preset:
        """The preset, with the env type's own fields (`ENV_PRESETS`; the door's presets as they are)."""
        changes = ENV_PRESETS.get(self.env.type, {}).get(self.preset, {})
        return dataclasses.replace(PRESETS[self.preset], **changes) if changes else PRESETS[self.preset]

    @property
    def env_knobs(self) -> dict[str, object]:
        """The env knobs set to other than the env's defaults (none: every command as before `env`)."""
        return changed_knobs(self.env, skip=_DERIVED)

    @property
    def env_args(self) -> list[str]:
        """`env_knobs` as `--env.<knob>=<value>` flags, for the recorder and every evaluation."""
        return [env_flag(key, value) for key, value in self.env_knobs.items()]

    @property
    def out(self) -> Path:
        """`output_dir`, default `outputs/benchmark/<preset>` (MetaWorld: `metaworld_<preset>`) with
        `_<knob>-<value>` for each knob of `env` set (`outputs/benchmark/cpu_cloud_source-crop_depth_noise-
        realsense_d435`)."""
        preset = f"metaworld_{self.preset}" if self.metaworld else self.preset
        parts = [preset, *(knob_folder_part(key, value) for key, value in self.env_knobs.items())]
        return Path(self.output_dir or f"outputs/benchmark/{'_'.join(parts)}")

    def task_dir(self, task: str | None = None) -> Path:
        """The folder of one set of demos and its trainings, evaluations and curves: the results folder
        (the door), or `<output_dir>/<task>` (MetaWorld)."""
        if self.metaworld:
            if task not in self.tasks:
                raise ValueError(f"task must be one of {self.tasks}, got {task!r}")
            return self.out / task
        return self.out

    def dataset_of(self, task: str | None = None) -> Path:
        """The demos (of `task` on MetaWorld)."""
        if self.metaworld:
            return Path(self.dataset_root) / task if self.dataset_root else self.task_dir(task) / "dataset"
        return self.dataset

    @property
    def dataset(self) -> Path:
        if self.metaworld:
            raise ValueError("MetaWorld has one dataset per task: dataset_of(task)")
        return Path(self.dataset_root) if self.dataset_root else self.out / "dataset"

    def camera_free_dataset_of(self, task: str | None = None) -> Path:
        """The demos without their cameras, beside them, for the methods that read no image."""
        dataset = self.dataset_of(task)
        return dataset.with_name(dataset.name + "_no_cameras")

    @property
    def camera_free_dataset(self) -> Path:
        return self.camera_free_dataset_of()

    def val_dataset_of(self, task: str | None = None) -> Path:
        """Held-out demonstrations of the training curves (always in the results folder)."""
        return self.task_dir(task) / "val_dataset"

    @property
    def val_dataset(self) -> Path:
        return self.val_dataset_of()

    def curves_file(self, method: Method, seed: int, task: str | None = None) -> Path:
        return self.task_dir(task) / "curves" / f"{method.name}_seed{seed}.png"

    def jobs_at_a_time(self) -> int:
        return self.local_jobs or self.settings.local_jobs

    def seed_list(self) -> list[int]:
        return list(self.seeds) if self.seeds is not None else list(self.settings.seeds)

    def device_name(self) -> str:
        return self.device or self.settings.device

    def config_file(self, method: Method) -> Path:
        path = Path(self.config_dir) / f"{method.policy}_{self.configs or self.settings.configs}.json"
        if not path.exists():
            raise FileNotFoundError(f"Training config {path} of method {method.name!r} does not exist.")
        return path

    def train_args(self, method: Method) -> tuple[str, ...]:
        """The method's own `lerobot-train` flags and those of the env type (`ENV_TRAIN_ARGS`)."""
        return (*method.train_args, *ENV_TRAIN_ARGS.get(self.env.type, {}).get(method.name, ()))

    def train_dir(self, method: Method, seed: int, task: str | None = None) -> Path:
        return self.task_dir(task) / "train" / (method.trained_as or method.name) / f"seed{seed}"

    def eval_dir(self, method: Method, seed: int, column: int | str, robot: str | None = None) -> Path:
        """Door: `eval/<method>/seed<S>/[<robot>/]variation<V>` (the training arm has no arm level, so the
        results folders of runs made before `eval_robots` stay valid). MetaWorld: `<task>/eval/<method>/
        seed<S>`, `column` the task."""
        if self.metaworld:
            return self.task_dir(column) / "eval" / method.name / f"seed{seed}"
        seed_dir = self.out / "eval" / method.name / f"seed{seed}"
        robot = robot or TRAIN_ROBOT
        return (seed_dir if robot == TRAIN_ROBOT else seed_dir / robot) / f"variation{column}"

    def eval_name(self, method: str, seed: int, column: int | str, robot: str | None = None) -> str:
        """How an evaluation is named in job names and the missing list, e.g. "act seed 0 ur5e variation 2"
        (no arm for the training arm, as before `eval_robots`) or "act seed 0 drawer-open-v3"."""
        if self.metaworld:
            return f"{method} seed {seed} {column}"
        return eval_name(method, seed, column, robot or TRAIN_ROBOT)


def eval_name(method: str, seed: int, variation: int, robot: str = TRAIN_ROBOT) -> str:
    """How an evaluation is named in job names and the missing list, e.g. "act seed 0 ur5e variation 2"
    (no arm for the training arm, as before `eval_robots`)."""
    arm = "" if robot == TRAIN_ROBOT else f"{robot} "
    return f"{method} seed {seed} {arm}variation {variation}"


@dataclass
class DemoConfig(BenchmarkConfig):
    """Arguments of `lerobot-door-demo`: `BenchmarkConfig` with the README's main job as defaults
    (objectcentric_act only, cpu preset, one seed, results in `outputs/demo`)."""

    policies: list[str] = field(default_factory=lambda: ["objectcentric_act"])
    seeds: list[int] | None = field(default_factory=lambda: [0])
    output_dir: str | None = "outputs/demo"


def training_budget(cfg: BenchmarkConfig, method: Method) -> dict:
    """Steps and batch size of a method's training: its config file, then the preset's overrides."""
    values = json.loads(cfg.config_file(method).read_text())
    for flag in cfg.settings.train_overrides:
        name, _, value = flag.removeprefix("--").partition("=")
        if name in ("steps", "batch_size"):
            values[name] = int(value)
    return {"steps": values["steps"], "batch_size": values["batch_size"]}
