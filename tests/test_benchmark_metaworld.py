"""`lerobot-door-benchmark --env.type=metaworld_pointcloud`: the plan of the five-task benchmark (its commands,
no subprocess), the knobs and errors, the report on synthetic evaluations (fast), and the `tiny` preset end to
end on one task through the real `lerobot-door-record`, `lerobot-train`, `lerobot-eval` console scripts (slow).
`lerobot-door-sweep --env.type=metaworld_pointcloud`: the placement cells of each task, their commands and the
maps on synthetic evaluations (fast).
"""

import dataclasses
import json
from pathlib import Path

import pytest

from lerobot_objectcentric import env_args
from lerobot_objectcentric.benchmark import run as benchmark
from lerobot_objectcentric.benchmark import sweep
from lerobot_objectcentric.benchmark.config import ENV_TYPES, METHODS, BenchmarkConfig
from lerobot_objectcentric.benchmark.jobs import COMMAND_LOG, EVAL_INFO
from lerobot_objectcentric.benchmark.paths import ABSOLUTE_PATH
from lerobot_objectcentric.benchmark.run import plan
from lerobot_objectcentric.benchmark.sweep_config import SweepConfig, cells, rejection
from lerobot_objectcentric.metaworld import tasks as metaworld_tasks
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig

TASKS = ["door-open-v3", "drawer-open-v3", "window-open-v3", "faucet-open-v3", "handle-pull-v3"]
OUT = "benchmarks/results/metaworld_cpu"
# The command (issue 38), as a user types it.
COMMAND = [
    "--preset=cpu",
    "--env.type=metaworld_pointcloud",
    f"--tasks=[{','.join(TASKS)}]",
    f"--output_dir={OUT}",
]
TRAINED = ["act", "dp3", "objectcentric_act", "objectcentric_act_base_frame"]


def _parse(*args: str) -> BenchmarkConfig:
    return env_args.parse_args(BenchmarkConfig, list(args), env_types=ENV_TYPES)


def _flags(command: list[str], prefix: str) -> list[str]:
    return [flag for flag in command if flag.startswith(prefix)]


def test_plan_records_trains_and_evaluates_each_task_with_its_own_demos(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # the train commands clear their (missing) output folders
    cfg = _parse(*COMMAND)
    assert cfg.policies == TRAINED  # the oracle-contact ablation needs a door knob
    assert cfg.settings.eval_episodes == 50 and cfg.settings.eval_batch_size == 1  # MetaWorld's protocol
    jobs = {job.name: job for job in plan(cfg)}
    # Per task: demos, held-out demos, the camera-free copy; per method and seed: train, curves, eval.
    assert len(jobs) == 5 * (3 + 4 * 3 * 3) + 1 and list(jobs)[-1] == "inference speed"
    out = Path(OUT)
    for task in TASKS:
        record = jobs[f"record 40 demos {task}"].command()
        assert Path(record[0]).name == "lerobot-door-record"
        assert record[1:] == [
            f"--repo_id=local/mw_{task}",
            f"--root={out / task / 'dataset'}",
            "--num_episodes=40",
            "--env.type=metaworld_pointcloud",
            f"--env.task={task}",
            "--seed=0",
            "--num_workers=2",
            "--max_failures=40",
        ]  # no placement knob: the recorder's one training placement
        validation = jobs[f"record 3 validation demos {task}"].command()
        assert "--seed=50000" in validation and f"--root={out / task / 'val_dataset'}" in validation
        for seed in (0, 1, 2):
            for method in TRAINED:
                train = jobs[f"train {method} seed {seed} {task}"]
                command = train.command()
                assert command[1] == f"--config_path={cfg.config_file(METHODS[method])}"
                assert f"--seed={seed}" in command and "--policy.device=cpu" in command
                assert command[-1] == f"--output_dir={out / task / 'train' / method / f'seed{seed}'}"
                frame = _flags(command, "--policy.object_frame")
                assert frame == (["--policy.object_frame=object"] if method == "objectcentric_act" else [])
                assert _flags(command, "--policy.use_object_frame") == (
                    ["--policy.use_object_frame=false"] if method == "objectcentric_act_base_frame" else []
                )
                data = "dataset" if method == "act" else "dataset_no_cameras"
                repo = f"local/mw_{task}" + ("" if method == "act" else "_no_cameras")
                assert _flags(command, "--dataset.") == [
                    f"--dataset.repo_id={repo}",
                    f"--dataset.root={out / task / data}",
                ]
                needs = (
                    f"record 40 demos {task}" if method == "act" else f"record demos without cameras {task}"
                )
                assert train.after == (needs,)
                evaluation = jobs[f"eval {method} seed {seed} {task}"]
                assert evaluation.after == (train.name,)
                command = evaluation.command()
                assert Path(command[0]).name == "lerobot-eval"
                assert command[
                    1
                ] == f"--policy.path={(out / task / 'train' / method / f'seed{seed}').resolve()}" + (
                    "/checkpoints/last/pretrained_model"
                )
                assert command[2:] == [
                    "--env.type=metaworld_pointcloud",
                    f"--env.task={task}",
                    f"--env.obs_type={'full' if method == 'act' else 'clouds'}",
                    "--eval.n_episodes=50",
                    "--eval.batch_size=1",
                    "--seed=100000",
                    "--policy.device=cpu",
                    f"--output_dir={out / task / 'eval' / method / f'seed{seed}'}",
                ]  # no object_xy / object_yaw_deg: MetaWorld's own randomisation
    speed = jobs["inference speed"]
    assert len(speed.after) == 5 * 4 * 3
    assert benchmark.speed_spec(cfg, [METHODS["dp3"]])["policies"]["dp3"] == {
        "train_dir": str(out / "door-open-v3" / "train" / "dp3" / "seed0"),
        "env": {"type": "metaworld_pointcloud", "task": "door-open-v3", "obs_type": "clouds"},
        "policy": {},
    }


def test_the_door_keeps_its_presets_and_defaults_and_metaworld_its_folder():
    door, metaworld = _parse(), _parse("--env.type=metaworld_pointcloud")
    assert door.settings.eval_episodes == 20 and door.settings.eval_batch_size == 2
    assert (
        door.variations == [1, 2, 3, 4] and door.eval_robots == ["panda"] and door.policies == list(METHODS)
    )
    assert metaworld.tasks == TASKS and metaworld.eval_robots == ["sawyer"]
    assert metaworld.out == Path("outputs/benchmark/metaworld_cpu")
    paper, tiny = (
        _parse("--env.type=metaworld_pointcloud", f"--preset={p}").settings for p in ("paper", "tiny")
    )
    assert paper.eval_episodes == 50 and paper.eval_batch_size == 8
    # tiny: the scripted policy needs up to 125 steps, so the demos keep the env's limit; evaluation stays short.
    assert (tiny.num_demos, tiny.episode_length, tiny.eval_episodes, tiny.eval_episode_length) == (
        2,
        None,
        1,
        15,
    )


def test_tiny_preset_shortens_metaworld_evaluations_with_the_env_episode_length(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    cfg = _parse("--preset=tiny", "--env.type=metaworld_pointcloud", "--tasks=[faucet-open-v3]")
    jobs = {job.name: job for job in plan(cfg)}
    assert "--env.episode_length=15" in jobs["eval objectcentric_act seed 0 faucet-open-v3"].command()
    assert not _flags(jobs["record 2 demos faucet-open-v3"].command(), "--env.episode_length")
    assert "--steps=2" in jobs["train act seed 0 faucet-open-v3"].command()


def test_metaworld_knobs_reach_every_recording_evaluation_and_the_folder_name(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    knobs = ["--env.object_xy=[0.05,0.85]", "--env.object_yaw_deg=15", "--env.num_points=512"]
    cfg = _parse(
        "--env.type=metaworld_pointcloud", "--tasks=[drawer-open-v3,door-open-v3]", "--seeds=[0]", *knobs
    )
    plain = _parse("--env.type=metaworld_pointcloud", "--tasks=[drawer-open-v3,door-open-v3]", "--seeds=[0]")
    assert cfg.out == Path(
        "outputs/benchmark/metaworld_cpu_object_xy-[0.05,0.85]_object_yaw_deg-15.0_num_points-512"
    )
    before = {job.name: job for job in plan(plain)}
    jobs = [job for job in plan(cfg) if job.kind in ("record", "eval") and "without cameras" not in job.name]
    assert len(jobs) == 2 * (2 + 4)
    flags = ["--env.object_xy=[0.05,0.85]", "--env.object_yaw_deg=15.0", "--env.num_points=512"]
    for job in jobs:
        command = job.command()
        assert set(flags) <= set(command), job.name
        old = [arg.replace(str(cfg.out), str(plain.out)) for arg in command if arg not in flags]
        assert old == before[job.name].command(), job.name
    env = benchmark.speed_spec(cfg, [METHODS["act"]])["policies"]["act"]["env"]
    assert env == {
        "object_xy": [0.05, 0.85], "object_yaw_deg": 15.0, "num_points": 512,
        "type": "metaworld_pointcloud", "task": "drawer-open-v3", "obs_type": "full",
    }  # fmt: skip


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--env.task=drawer-open-v3"], r"env\.task is set by the benchmark \(--tasks"),
        (["--env.obs_type=state"], r"env\.obs_type is set by the benchmark"),
        (["--env.episode_length=100"], r"env\.episode_length is set by the benchmark"),
        (
            ["--env.cloud_source=crop"],
            r"--env\.cloud_source is not a knob of --env\.type=metaworld_pointcloud",
        ),
        (["--tasks=[push-v3]"], r"tasks must be a non-empty subset of \['door-open-v3'"),
        (["--tasks=[door-open-v3,door-open-v3]"], r"tasks must be a non-empty subset"),
        (["--variations=[1,2]"], r"variations are the door's; MetaWorld's columns are --tasks"),
        (
            ["--policies=[objectcentric_act_oracle_contact]"],
            r"does not run on --env\.type=metaworld_pointcloud",
        ),
        (["--eval_robots=[panda]"], r"MetaWorld has one arm, \[sawyer\]"),
        # Inside the default task's (door-open-v3) range, outside the drawer's.
        (["--env.object_xy=[0.2,0.99]"], r"object_xy=\[0\.2, 0\.99\] is outside the range .* drawer-open-v3"),
    ],
)
def test_bad_metaworld_argument_gets_an_error_naming_it(args, match):
    with pytest.raises(ValueError, match=match):
        _parse("--env.type=metaworld_pointcloud", *args)


def test_door_refuses_the_metaworld_tasks():
    with pytest.raises(ValueError, match=r"tasks are MetaWorld's"):
        _parse("--tasks=[door-open-v3]")


def _fake_eval_info(cfg: BenchmarkConfig, method: str, seed: int, task: str, success: float) -> None:
    path = cfg.eval_dir(METHODS[method], seed, task) / EVAL_INFO
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"overall": {"pc_success": success, "n_episodes": 50, "eval_s": 1.0}}))


def test_report_gives_a_column_per_task_with_the_mean_over_seeds_and_their_number(tmp_path):
    cfg = BenchmarkConfig(
        env=MetaworldPointcloudEnvConfig(),
        output_dir=str(tmp_path),
        policies=["act", "objectcentric_act"],
        report_only=True,
    )
    with pytest.raises(FileNotFoundError, match=r"No eval_info\.json under .*\*/eval completes a seed"):
        benchmark.run(cfg)
    for seed, success in ((0, 100.0), (1, 80.0), (2, 60.0)):
        for task in TASKS:
            _fake_eval_info(cfg, "objectcentric_act", seed, task, success)
    for task in TASKS[:-1]:  # act seed 0 has not yet been evaluated on handle-pull
        _fake_eval_info(cfg, "act", 0, task, 10.0)
    results = benchmark.run(cfg)

    assert results["settings"]["tasks"] == TASKS and results["settings"]["train_robot"] == "sawyer"
    assert results["settings"]["eval_episodes"] == 50 and "variations" not in results["settings"]
    assert results["settings"]["datasets"]["window-open-v3"] == "window-open-v3/dataset"
    assert list(results["summary"]) == ["objectcentric_act"]  # act has no seed evaluated on every task
    entry = results["summary"]["objectcentric_act"]
    assert list(entry) == [*TASKS, "average", "seeds"]
    assert (
        entry["faucet-open-v3"]["per_seed"] == [100.0, 80.0, 60.0] and entry["faucet-open-v3"]["mean"] == 80.0
    )
    assert entry["average"]["std"] == pytest.approx(20.0)
    row = next(r for r in results["evaluations"] if r["method"] == "act" and r["task"] == "door-open-v3")
    assert row["eval_info"] == "door-open-v3/eval/act/seed0/eval_info.json" and row["robot"] == "sawyer"
    assert "act seed 0 handle-pull-v3" in results["missing"]

    table = (tmp_path / "table.md").read_text()
    assert table.startswith(f"# MetaWorld ({', '.join(TASKS)}), preset `cpu`")
    assert f"| Method | {' | '.join(TASKS)} | average (%) | seeds |" in table
    label = METHODS["objectcentric_act"].label
    assert f"| {label} | " + " | ".join(["80.0 ± 20.0"] * 6) + " | 0, 1, 2 (3 seeds) |" in table
    assert "50 episodes per task and seed, MetaWorld's own randomisation" in table
    assert "Not evaluated yet: act seed 0: handle-pull-v3; act seeds 1, 2." in table
    assert "Paper" not in table and (tmp_path / "success.png").stat().st_size > 0
    # Every path in results.json is relative to the results folder, the task names untouched.
    text = (tmp_path / "results.json").read_text()
    assert str(tmp_path) not in text and not ABSOLUTE_PATH.search(text)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_tiny_metaworld_benchmark_on_one_task_through_the_console_scripts(tmp_path):
    out = tmp_path / "bench"
    cfg = BenchmarkConfig(
        preset="tiny",
        env=MetaworldPointcloudEnvConfig(),
        tasks=["drawer-open-v3"],
        policies=["objectcentric_act"],
        output_dir=str(out),
    )
    results = benchmark.run(cfg)

    for name in ("results.json", "table.md", "success.png", "speed.json", COMMAND_LOG):
        assert (out / name).stat().st_size > 0, name
    info = json.loads((out / "drawer-open-v3/eval/objectcentric_act/seed0" / EVAL_INFO).read_text())
    assert info["overall"]["n_episodes"] == 1
    assert results["summary"]["objectcentric_act"]["drawer-open-v3"]["per_seed"] == [
        info["overall"]["pc_success"]
    ]
    meta = json.loads((out / "drawer-open-v3/dataset/meta/info.json").read_text())
    assert meta["total_episodes"] == 2 and meta["robot_type"] == "sawyer"
    ran = {r["job"]: r["command"] for r in map(json.loads, (out / COMMAND_LOG).read_text().splitlines())}
    assert list(ran)[-1] == "inference speed" and len(ran) == 7
    train = ran["train objectcentric_act seed 0 drawer-open-v3"]
    assert train[0] == "lerobot-train" and "--policy.object_frame=object" in train
    assert "--dataset.root=drawer-open-v3/dataset_no_cameras" in train
    evaluation = ran["eval objectcentric_act seed 0 drawer-open-v3"]
    assert evaluation[0] == "lerobot-eval" and "--env.task=drawer-open-v3" in evaluation
    assert "--env.episode_length=15" in evaluation and "--env.obs_type=clouds" in evaluation
    assert results["curves"] == ["drawer-open-v3/curves/objectcentric_act_seed0.png"]
    assert results["speed"]["policies"]["objectcentric_act"]["chunk_ms"] > 0
    assert "| Ours (object-centric) | " in (out / "table.md").read_text()

    # A second run launches nothing; the report alone gives the same summary.
    again = benchmark.run(cfg)
    assert {r["status"] for r in again["this_run"]} == {"reused"} and len(again["this_run"]) == 7
    only = benchmark.run(dataclasses.replace(cfg, report_only=True))
    assert only["summary"] == results["summary"] and only["this_run"] == []


def _parse_sweep(*args: str) -> SweepConfig:
    return env_args.parse_args(SweepConfig, list(args), env_types=ENV_TYPES)


def test_sweep_maps_each_task_beyond_metaworld_range_within_the_arm_reach(tmp_path):
    cfg = _parse_sweep(
        "--env.type=metaworld_pointcloud", f"--benchmark_dir={tmp_path}", "--policies=[objectcentric_act,act]"
    )
    assert cfg.tasks == TASKS and cfg.axes == ["placement"] and cfg.out == tmp_path / "sweep" / "cpu"
    jobs = sweep.plan(cfg)
    assert len(jobs) == 2 * 5 * 27 and len({job.name for job in jobs}) == len(jobs)
    for task in TASKS:
        spec = metaworld_tasks.get_task(task)
        placements = cells(cfg, task)["placement"]
        xs, ys = sorted({c.coords["x"] for c in placements}), sorted({c.coords["y"] for c in placements})
        assert (xs[0], ys[0], xs[-1], ys[-1]) == pytest.approx((*spec.xy_low, *spec.xy_high))
        assert sorted({c.coords["yaw_deg"] for c in placements}) == [-30.0, 0.0, 30.0]
        assert sum(not c.coords["in_metaworld_range"] for c in placements) >= 24  # mostly beyond MetaWorld's
        assert all(rejection(cfg, c, task) is None for c in placements)
    job = next(j for j in jobs if j.name == "sweep act seed 0 faucet-open-v3 placement x+0.25_y+0.65_yaw-30")
    command = job.command()
    assert (
        command[1]
        == f"--policy.path={tmp_path / 'faucet-open-v3/train/act/seed0/checkpoints/last/pretrained_model'}"
    )
    assert command[2:] == [
        "--env.type=metaworld_pointcloud",
        "--env.task=faucet-open-v3",
        "--env.obs_type=full",
        "--env.object_xy=[0.25,0.65]",
        "--env.object_yaw_deg=-30.0",
        "--eval.n_episodes=10",
        "--eval.batch_size=1",
        "--seed=100000",
        "--policy.device=cpu",
        f"--output_dir={cfg.out / 'eval/act/seed0/faucet-open-v3/placement/x+0.25_y+0.65_yaw-30'}",
    ]
    # A knob of the base env reaches every cell and names the folder; the cell's placement wins over the base's.
    based = _parse_sweep(
        "--env.type=metaworld_pointcloud", f"--benchmark_dir={tmp_path}", "--policies=[act]", "--grid=tiny",
        "--tasks=[drawer-open-v3]", "--env.num_points=512", "--env.object_yaw_deg=20",
    )  # fmt: skip
    assert based.out == tmp_path / "sweep" / "tiny_object_yaw_deg-20.0_num_points-512"
    (command,) = [job.command() for job in sweep.plan(based)]
    assert "--env.num_points=512" in command and _flags(command, "--env.object_yaw_deg") == [
        "--env.object_yaw_deg=10.0"
    ]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--env.task=drawer-open-v3"], r"env\.task: the sweep maps each of --tasks"),
        (["--axes=[door_scale]"], r"axes must be a non-empty subset of \['placement'\]"),
        (["--grid=huge"], r"grid must be one of \['cpu', 'fine', 'tiny'\]"),
        (["--tasks=[push-v3]"], r"tasks must be a non-empty subset"),
        (
            ["--policies=[objectcentric_act_oracle_contact]"],
            r"does not run on --env\.type=metaworld_pointcloud",
        ),
        (["--env.obs_type=clouds"], r"obs_type is each method's"),
    ],
)
def test_bad_metaworld_sweep_argument_gets_an_error_naming_it(args, match):
    with pytest.raises(ValueError, match=match):
        _parse_sweep("--env.type=metaworld_pointcloud", *args)


def test_sweep_report_draws_one_placement_map_per_task_and_method(tmp_path):
    cfg = SweepConfig(
        env=MetaworldPointcloudEnvConfig(),
        benchmark_dir=str(tmp_path),
        policies=["objectcentric_act"],
        tasks=["drawer-open-v3", "window-open-v3"],
        report_only=True,
    )
    done = cells(cfg, "window-open-v3")["placement"][:4]
    for i, cell in enumerate(done):
        info = cfg.cell_dir("objectcentric_act", "placement", cell, "window-open-v3") / EVAL_INFO
        info.parent.mkdir(parents=True)
        info.write_text(json.dumps({"overall": {"pc_success": 10.0 * i}}))
    results = sweep.run(cfg)
    rows = results["methods"]["objectcentric_act"]["placement"]
    assert [(r["task"], r["cell"], r["pc_success"]) for r in rows] == [
        ("window-open-v3", cell.name, 10.0 * i) for i, cell in enumerate(done)
    ]
    assert len(results["missing"]) == 2 * 27 - 4
    assert results["settings"]["robot"] == "sawyer"
    assert list(results["settings"]["task_values"]["drawer-open-v3"]["x"]) == [-0.3, 0.0, 0.3]
    assert (cfg.out / "placement_map_objectcentric_act_window-open-v3.png").stat().st_size > 0
    assert not (cfg.out / "placement_map_objectcentric_act_drawer-open-v3.png").exists()  # nothing evaluated
