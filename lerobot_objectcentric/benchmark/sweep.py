"""`lerobot-door-sweep`: where each method works, as maps over door placements, door sizes and camera views.

Evaluates the checkpoints of a `lerobot-door-benchmark` results folder with `lerobot-eval` on a grid of
settings inside the env's knob ranges: door placements (x, y, yaw), door scales at the training placement,
and the camera moved along an arc around the door. Each cell is one `lerobot-eval` run (a benchmark job:
finished cells are reused, so an interrupted sweep resumes), and `sweep_report` draws the maps.

    lerobot-door-sweep --benchmark_dir=outputs/benchmark/cpu --grid=cpu
    lerobot-door-sweep --benchmark_dir=... --grid=fine --policies=[objectcentric_act] --episodes=40
    lerobot-door-sweep --benchmark_dir=outputs/benchmark/cpu --env.robot=ur5e   # Panda-trained, on the UR5e
    lerobot-door-sweep --benchmark_dir=... --env.type=door --env.door_scale=1.1   # every cell, a bigger door
    lerobot-door-sweep --env.type=metaworld_pointcloud --benchmark_dir=benchmarks/results/metaworld_cpu

The env's knobs are those of `lerobot-eval` (`--env.<knob>`, the door's also spelt plainly: `--robot=ur5e`):
the base setting of every cell, under the cell's own knobs (`SweepConfig`).

Layout of `output_dir` (default `<benchmark_dir>/sweep/<grid>`, `<benchmark_dir>/sweep/<grid>_<robot>` on
another arm than the Panda, and `_<knob>-<value>` for each other knob of the base env set):
`eval/<method>/seed<S>/<axis>/<cell>/`, `logs/`, `commands.jsonl`, `sweep.json` (every cell's success), `placement_map_<method>.png`,
`door_scale.png`, `camera_arc.png`. A cell whose setting the env rejects (a door placed through the arm, in
the corner of the knob ranges nearest the robot) is not evaluated; `sweep.json` gives the reason.

On MetaWorld (`--env.type=metaworld_pointcloud`, a MetaWorld benchmark's folder) the cells are each task's object
placements (`sweep_config.METAWORLD_GRIDS`: `object_xy` over the arm's reach, beyond MetaWorld's own range, and
`object_yaw_deg` within +-30 deg), in `eval/<method>/seed<S>/<task>/placement/<cell>/`, and each method gets one
map per task, `placement_map_<method>_<task>.png`.
"""

import itertools

from lerobot.utils.utils import init_logging

from lerobot_objectcentric import env_args
from lerobot_objectcentric.benchmark import sweep_report
from lerobot_objectcentric.benchmark.config import ENV_TYPES, METHODS, job_env
from lerobot_objectcentric.benchmark.jobs import Job, eval_job
from lerobot_objectcentric.benchmark.launchers import LocalLauncher
from lerobot_objectcentric.benchmark.run import EVAL_SEED
from lerobot_objectcentric.benchmark.sweep_config import SweepConfig, cells, env_flag, rejection


def plan(cfg: SweepConfig) -> list[Job]:
    """One `lerobot-eval` job per (method, [MetaWorld task,] axis, cell), method by method."""
    bench = cfg.benchmark()
    settings = bench.settings  # the preset, with MetaWorld's own fields there
    base = cfg.base_knobs  # `--env.episode_length` given overrides the preset's
    preset_length = settings.eval_episode_length
    length = (
        [] if preset_length is None or "episode_length" in base else [f"--env.episode_length={preset_length}"]
    )
    jobs = []
    for name, task in itertools.product(cfg.policies, cfg.task_list):
        method = METHODS[name]
        train_dir = bench.train_dir(method, cfg.seed, task)
        where = (
            ["--env.type=metaworld_pointcloud", f"--env.task={task}"]
            if cfg.metaworld
            else ["--env.type=door", f"--env.variation={cfg.env.variation}"]
        )
        for axis, axis_cells in cells(cfg, task).items():
            for cell in axis_cells:
                if rejection(cfg, cell, task) is not None:
                    continue
                own = dict(cell.env_kwargs)
                args = [
                    *where,
                    *(env_flag(key, value) for key, value in base.items() if key not in own),
                    f"--env.obs_type={method.obs_type}",
                    *length,
                    *cell.env_args,
                    f"--eval.n_episodes={cfg.n_episodes}",
                    f"--eval.batch_size={settings.eval_batch_size}",
                    f"--seed={EVAL_SEED}",
                    f"--policy.device={bench.device_name()}",
                    *method.eval_args,
                ]
                job_name = f"sweep {name} seed {cfg.seed} {f'{task} ' if task else ''}{axis} {cell.name}"
                cell_dir = cfg.cell_dir(name, axis, cell, task)
                jobs.append(eval_job(job_name, f"sweep/{name}", cell_dir, train_dir, args))
    return jobs


def run(cfg: SweepConfig) -> dict:
    """Run (or resume) the sweep and write `sweep.json` and the figures; return the results."""
    cfg.out.mkdir(parents=True, exist_ok=True)
    if not cfg.report_only:
        launcher = LocalLauncher(cfg.benchmark().jobs_at_a_time())
        launcher.run(plan(cfg), cfg.out, job_env(cfg.benchmark().settings))
    results = sweep_report.write(cfg)
    print(f"Sweep results in {cfg.out.resolve()}")
    return results


def main() -> None:
    init_logging()
    run(env_args.parse_or_exit(SweepConfig, env_types=ENV_TYPES))


if __name__ == "__main__":
    main()
