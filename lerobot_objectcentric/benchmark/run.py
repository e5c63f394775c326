"""`lerobot-door-benchmark`: the paper's Table 4-1 (spatial generalisation) and inference speed, in one command.

Records (or reuses) the variation-1 demonstrations with `lerobot-door-record`, trains every method with
`lerobot-train` on `configs/<policy>_<preset>.json` for each seed, evaluates each
final checkpoint on door variations 1-4 with `lerobot-eval`, times every policy side by side (`speed.py`)
and writes the results folder (`report.py`). Every step is a subprocess of LeRobot's or this plugin's console scripts, so the
numbers are those a user gets from the same commands. Finished work is reused; see `jobs`.

The door env's knobs, as in `lerobot-eval` (`--env.<knob>`), set the sensing (or any other knob) of every
command: the recorder's and every evaluation's, so every method trains and is evaluated on the same
observations (`BenchmarkConfig.env`):

    lerobot-door-benchmark --preset=cpu --env.cloud_source=crop --env.depth_noise=realsense_d435

`lerobot-door-demo` is the same orchestration with the `demo` selection: the `cpu` preset, only
`objectcentric_act`, one seed.

On MetaWorld (`--env.type=metaworld_pointcloud`) the table's columns are tasks: each task of `--tasks` gets its own
demos (at the recorder's one training placement), trainings and evaluation (MetaWorld's own placement
randomisation, 50 episodes per seed), all in `<output_dir>/<task>/`:

    lerobot-door-benchmark --preset=cpu --env.type=metaworld_pointcloud \
        --tasks='[door-open-v3,drawer-open-v3,window-open-v3,faucet-open-v3,handle-pull-v3]' \
        --output_dir=benchmarks/results/metaworld_cpu

Layout of `output_dir` (default `outputs/benchmark/<preset>`, with `_<knob>-<value>` for each env knob set):
`dataset/` (LeRobotDataset), `train/<method>/seed<S>/` (lerobot-train output),
`eval/<method>/seed<S>/variation<V>/eval_info.json` (`eval/<method>/seed<S>/<robot>/variation<V>/` on the
other `--eval_robots`), `logs/`, `commands.jsonl`, `speed.json`,
`results.json`, `table.md`, `success.png`. MetaWorld (default `outputs/benchmark/metaworld_<preset>`):
`<task>/dataset/`, `<task>/train/<method>/seed<S>/`, `<task>/eval/<method>/seed<S>/eval_info.json`, `<task>/curves/`,
and the same files at the top.
"""

import itertools
import json

from lerobot.utils.utils import init_logging

from lerobot_objectcentric import env_args
from lerobot_objectcentric.benchmark import report
from lerobot_objectcentric.benchmark.config import (
    ENV_TYPES,
    METHODS,
    TRAIN_ROBOT,
    BenchmarkConfig,
    DemoConfig,
    Method,
    job_env,
    training_budget,
)
from lerobot_objectcentric.benchmark.jobs import (
    Job,
    camera_free_copy_job,
    curves_job,
    eval_job,
    log_file,
    record_job,
    speed_job,
    train_job,
)
from lerobot_objectcentric.benchmark.launchers import Launcher, make_launcher
from lerobot_objectcentric.record import DoorRecordConfig

REPO_ID = "local/door_v1"
CAMERA_FREE_REPO_ID = "local/door_v1_no_cameras"
VAL_REPO_ID = "local/door_val"
EVAL_SEED = 100_000  # first evaluation episode seed: far from the demonstration seeds (0, 1, ...)
VAL_SEED = 50_000  # first held-out demonstration seed: neither a training demo's nor an evaluation's


def repo_ids(task: str | None) -> tuple[str, str, str]:
    """(demos, demos without cameras, held-out demos) dataset ids: the door's, or `local/mw_<task>`'s."""
    if task is None:
        return REPO_ID, CAMERA_FREE_REPO_ID, VAL_REPO_ID
    return f"local/mw_{task}", f"local/mw_{task}_no_cameras", f"local/mw_{task}_val"


def _reads_images(method: Method) -> bool:
    """Whether the method's policy reads the camera images (evaluated with the colour render)."""
    return method.obs_type == "full"


def _train_args(cfg: BenchmarkConfig, method: Method, seed: int, task: str | None = None) -> list[str]:
    demos, camera_free, _ = repo_ids(task)
    repo_id, root = (
        (demos, cfg.dataset_of(task))
        if _reads_images(method)
        else (camera_free, cfg.camera_free_dataset_of(task))
    )
    return [
        f"--config_path={cfg.config_file(method)}",
        f"--dataset.repo_id={repo_id}",
        f"--dataset.root={root}",
        f"--seed={seed}",
        f"--policy.device={cfg.device_name()}",
        *cfg.train_args(method),
        *cfg.settings.train_overrides,
        *(["--policy.use_amp=true"] if cfg.amp else []),
    ]


def _env_args(cfg: BenchmarkConfig, column: int | str, robot: str | None = None) -> list[str]:
    """The env part of an evaluation: the door's variation (and arm), or the MetaWorld task."""
    if cfg.metaworld:
        return [f"--env.type={cfg.env.type}", f"--env.task={column}"]
    arm = [] if robot in (None, TRAIN_ROBOT) else [f"--env.robot={robot}"]  # the training arm's as before
    return ["--env.type=door", f"--env.variation={column}", *arm]


def _eval_args(
    cfg: BenchmarkConfig, method: Method, column: int | str, robot: str | None = None
) -> list[str]:
    settings = cfg.settings
    length = (
        []
        if settings.eval_episode_length is None
        else [f"--env.episode_length={settings.eval_episode_length}"]
    )
    return [
        *_env_args(cfg, column, robot),
        f"--env.obs_type={method.obs_type}",
        *length,
        *cfg.env_args,  # the demos' sensing (none set: the commands as before `env`)
        f"--eval.n_episodes={settings.eval_episodes}",
        f"--eval.batch_size={settings.eval_batch_size}",
        f"--seed={EVAL_SEED}",
        f"--policy.device={cfg.device_name()}",
        # An amp checkpoint evaluates in float32: LeRobot 0.6.1's rollout turns a bfloat16 action into numpy,
        # which cannot hold it (huggingface/lerobot#2956).
        *(["--policy.use_amp=false"] if cfg.amp else []),
        *method.eval_args,
    ]


def _record_args(cfg: BenchmarkConfig, seed: int, task: str | None) -> list[str]:
    """`lerobot-door-record`'s flags (other than the dataset's): the door's variation 1, or the MetaWorld
    task at the recorder's one training placement (its defaults)."""
    settings = cfg.settings
    if task is None:
        args = [f"--seed={seed}", "--variation=1", f"--num_workers={settings.record_workers}"]
        length = [] if settings.episode_length is None else [f"--episode_length={settings.episode_length}"]
    else:
        # The scripted door-open policy fails one start pose in three (40 demos kept, 20 dropped: the
        # recorder's default limit), so the limit is one failure per demo wanted, or the recorder's.
        failures = max(settings.num_demos, DoorRecordConfig.max_failures)
        args = [f"--env.type={cfg.env.type}", f"--env.task={task}", f"--seed={seed}"]
        args += [f"--num_workers={settings.record_workers}", f"--max_failures={failures}"]
        length = (
            [] if settings.episode_length is None else [f"--env.episode_length={settings.episode_length}"]
        )
    return [*args, *length, *cfg.env_args]  # also those of the held-out demos


def plan(cfg: BenchmarkConfig) -> list[Job]:
    """Every job of the run, in order: per set of demos (the door's, or each MetaWorld task's), record the
    demos and the held-out demos (and copy the demos without their cameras for the methods that read no
    image); per trained method and seed, the training, its curves and then the evaluations of its checkpoint
    (so results come in while the run goes on); then the speed measurement."""
    methods = [METHODS[name] for name in cfg.policies]
    jobs, trainings = [], []
    for task in cfg.demo_sets:
        jobs += _demo_set_jobs(cfg, methods, task, trainings)
    if cfg.measure_speed:
        spec = speed_spec(cfg, methods)
        jobs.append(speed_job(cfg.out / "speed_spec.json", spec, cfg.out / "speed.json", tuple(trainings)))
    return jobs


def _demo_set_jobs(
    cfg: BenchmarkConfig, methods: list[Method], task: str | None, trainings: list[str]
) -> list[Job]:
    """The jobs of one set of demos (`plan`); the names of its trainings are appended to `trainings`."""
    settings = cfg.settings
    of = "" if task is None else f" {task}"  # job names: those of the door's one set as before
    demos_id, camera_free_id, val_id = repo_ids(task)
    record = record_job(cfg.dataset_of(task), demos_id, settings.num_demos, _record_args(cfg, 0, task),
                        f"record {settings.num_demos} demos{of}")  # fmt: skip
    jobs = [record]
    if settings.val_demos:
        name = f"record {settings.val_demos} validation demos{of}"
        val_args = _record_args(cfg, VAL_SEED, task)
        val_record = record_job(cfg.val_dataset_of(task), val_id, settings.val_demos, val_args, name)
        jobs.append(val_record)
    trained = [m for m in METHODS.values() if any((x.trained_as or x.name) == m.name for x in methods)]
    if not all(_reads_images(m) for m in trained):
        copy = (camera_free_id, cfg.camera_free_dataset_of(task))
        no_cameras = camera_free_copy_job(
            f"record demos without cameras{of}", (demos_id, cfg.dataset_of(task)), copy, (record.name,)
        )
        jobs.append(no_cameras)
    for method in trained:
        steps = training_budget(cfg, method)["steps"]
        needs = (record.name,) if _reads_images(method) else (no_cameras.name,)
        for seed in cfg.seed_list():
            train_dir = cfg.train_dir(method, seed, task)
            name, args = f"train {method.name} seed {seed}{of}", _train_args(cfg, method, seed, task)
            train = train_job(name, f"train/{method.name}", train_dir, steps, args, cfg.train_gpus, needs)
            jobs.append(train)
            trainings.append(train.name)
            if settings.val_demos:
                val = [
                    f"--val_repo_id={val_id}",
                    f"--val_root={cfg.val_dataset_of(task)}",
                    f"--device={cfg.device_name()}",
                    f"--relative_to={cfg.out}",  # the footer names the training as `train/<method>/seed<S>`
                ]
                name = f"curves {method.name} seed {seed}{of}"
                output = cfg.curves_file(method, seed, task)
                after = (train.name, val_record.name)
                jobs.append(curves_job(name, train_dir, log_file(cfg.out, train), output, val, after))
            for evaluated in [m for m in methods if (m.trained_as or m.name) == method.name]:
                for robot, column in itertools.product(cfg.eval_robots, cfg.evaluated_on(task)):
                    name = f"eval {cfg.eval_name(evaluated.name, seed, column, robot)}"
                    eval_dir = cfg.eval_dir(evaluated, seed, column, robot)
                    args = _eval_args(cfg, evaluated, column, robot)
                    key = f"eval/{evaluated.name}/{robot}"
                    jobs.append(eval_job(name, key, eval_dir, train_dir, args, after=(train.name,)))
    return jobs


def speed_spec(cfg: BenchmarkConfig, methods: list[Method]) -> dict:
    """What `speed.py` times: each method's first-seed checkpoint in its evaluation env (the door's
    variation 1, or the first MetaWorld task, with its env type)."""
    seed, task = cfg.seed_list()[0], cfg.demo_sets[0]
    where = {"type": cfg.env.type, "task": task} if cfg.metaworld else {"variation": 1}
    policies = {}
    for method in methods:
        env = {**cfg.env_knobs, **where, "obs_type": method.obs_type}
        policy = {}
        for flag in method.eval_args:
            name, _, value = flag.removeprefix("--").partition("=")
            group, _, key = name.partition(".")
            (env if group == "env" else policy)[key] = (
                json.loads(value) if value in ("true", "false") else value
            )
        train_dir = cfg.train_dir(method, seed, task)
        policies[method.name] = {"train_dir": str(train_dir), "env": env, "policy": policy}
    return {"device": cfg.device_name(), "policies": policies}


def run(cfg: BenchmarkConfig, launcher: Launcher | None = None) -> dict:
    """Run (or resume) the benchmark and write the results folder; return the results.

    Args:
        cfg: The benchmark.
        launcher: Where the jobs run; default the one `cfg.launcher` names.
    """
    cfg.out.mkdir(parents=True, exist_ok=True)
    env = job_env(cfg.settings)
    if launcher is None:
        use_gpus = cfg.device_name() != "cpu"
        launcher = make_launcher(cfg.launcher, cfg.slurm, cfg.train_gpus, use_gpus, cfg.jobs_at_a_time())
    this_run = [] if cfg.report_only else launcher.run(plan(cfg), cfg.out, env)
    results = report.write_results(cfg, this_run)
    print("\n\n".join([report.success_table(results), *report.transfer_sections(results)]))
    print(f"Results in {cfg.out.resolve()}")
    return results


def main() -> None:
    init_logging()
    run(env_args.parse_or_exit(BenchmarkConfig, env_types=ENV_TYPES))


def demo_main() -> None:
    """`lerobot-door-demo`: the whole loop on the embedded defaults (objectcentric_act, cpu preset, 1 seed)."""
    init_logging()
    run(env_args.parse_or_exit(DemoConfig, env_types=["door"]))


if __name__ == "__main__":
    main()
