"""`lerobot-door-benchmark`: job planning and reuse logic (fast), and the `tiny` preset end to end through the
real `lerobot-door-record`, `lerobot-train` and `lerobot-eval` console scripts (slow; covers `act` and `dp3`
training and evaluation by the CLIs), including reuse of finished work and resuming an extended training.
"""

import dataclasses
import json
import os
import shutil
import sys
import time
from datetime import datetime
from pathlib import Path

import draccus
import pytest
from PIL import Image

from lerobot_objectcentric import env_args
from lerobot_objectcentric.benchmark import config as benchmark_config
from lerobot_objectcentric.benchmark import run as benchmark
from lerobot_objectcentric.benchmark.config import METHODS, BenchmarkConfig, DemoConfig, training_budget
from lerobot_objectcentric.benchmark.jobs import (
    COMMAND_LOG,
    EVAL_INFO,
    Job,
    camera_keys,
    checkpoint_step,
    eval_job,
    time_left,
    train_job,
)
from lerobot_objectcentric.benchmark.launchers import LocalLauncher, SlurmConfig, SubmititLauncher
from lerobot_objectcentric.benchmark.paths import ABSOLUTE_PATH
from lerobot_objectcentric.benchmark.report import summarise
from lerobot_objectcentric.benchmark.run import plan


def _fake_checkpoint(train_dir: Path, step: int) -> Path:
    """The files of a `lerobot-train` checkpoint that the benchmark reads, with the `last` link."""
    checkpoint = train_dir / "checkpoints" / f"{step:06d}"
    (checkpoint / "training_state").mkdir(parents=True)
    (checkpoint / "training_state" / "training_step.json").write_text(json.dumps({"step": step}))
    (checkpoint / "pretrained_model").mkdir()
    (checkpoint / "pretrained_model" / "train_config.json").write_text("{}")
    (checkpoint / "pretrained_model" / "model.safetensors").write_text("")
    (train_dir / "checkpoints" / "last").symlink_to(checkpoint.name)
    return checkpoint


def test_training_without_checkpoint_starts_over(tmp_path):
    train_dir = tmp_path / "train"
    (train_dir / "stale").mkdir(parents=True)  # an interrupted run that never saved
    job = train_job("train x", "train/x", train_dir, steps=10, args=["--config_path=c.json"])
    assert not job.done()
    command = job.command()
    assert command[1:] == ["--config_path=c.json", f"--output_dir={train_dir}"]
    assert not train_dir.exists()  # lerobot-train refuses an existing output folder


def test_training_with_partial_checkpoint_resumes_to_the_budget(tmp_path):
    train_dir = tmp_path / "train"
    checkpoint = _fake_checkpoint(train_dir, step=4)
    job = train_job("train x", "train/x", train_dir, steps=10, args=["--config_path=c.json"])
    assert checkpoint_step(train_dir) == 4 and not job.done()
    assert job.command()[1:] == [
        f"--config_path={checkpoint.parent / 'last' / 'pretrained_model' / 'train_config.json'}",
        "--resume=true",
        "--steps=10",
    ]
    assert train_job("train x", "train/x", train_dir, steps=4, args=[]).done()


def test_evaluation_older_than_its_checkpoint_is_redone(tmp_path):
    train_dir, eval_dir = tmp_path / "train", tmp_path / "eval"
    checkpoint = _fake_checkpoint(train_dir, step=4)
    job = eval_job("eval x", "eval/x", eval_dir, train_dir, ["--env.type=door"])
    assert not job.done()
    assert job.command()[1] == f"--policy.path={checkpoint.resolve() / 'pretrained_model'}"
    eval_dir.mkdir()
    (eval_dir / EVAL_INFO).write_text("{}")
    assert job.done()
    weights = checkpoint / "pretrained_model" / "model.safetensors"
    os.utime(weights, (time.time() + 10, time.time() + 10))  # the training was extended afterwards
    assert not job.done()


def test_plan_trains_once_per_seed_and_reuses_the_training_of_inference_ablations(tmp_path):
    cfg = BenchmarkConfig(preset="cpu", output_dir=str(tmp_path), seeds=[0, 1])
    jobs = plan(cfg)
    names = [job.name for job in jobs]
    assert names[0] == "record 40 demos" and names[-1] == "inference speed"
    trainings = [n for n in names if n.startswith("train ")]
    assert len(trainings) == 4 * 2  # act, dp3, objectcentric_act and its base-frame ablation
    assert "train objectcentric_act_oracle_contact seed 0" not in names
    assert len([n for n in names if n.startswith("eval ")]) == len(METHODS) * 2 * 4
    oracle = cfg.eval_dir(METHODS["objectcentric_act_oracle_contact"], 1, 3)
    assert oracle == tmp_path / "eval" / "objectcentric_act_oracle_contact" / "seed1" / "variation3"
    assert cfg.train_dir(METHODS["objectcentric_act_oracle_contact"], 1) == cfg.train_dir(
        METHODS["objectcentric_act"], 1
    )


def test_methods_that_read_no_image_train_on_a_copy_of_the_demos_without_videos(tmp_path):
    cfg = BenchmarkConfig(output_dir=str(tmp_path), seeds=[0])
    jobs = {job.name: job for job in plan(cfg)}

    def dataset_flags(name: str) -> list[str]:
        return [flag for flag in jobs[name].command() if flag.startswith("--dataset.")]

    assert dataset_flags("train act seed 0") == [
        "--dataset.repo_id=local/door_v1",
        f"--dataset.root={cfg.dataset}",
    ]
    copy = tmp_path / "dataset_no_cameras"
    for method in ("dp3", "objectcentric_act", "objectcentric_act_base_frame"):
        flags = dataset_flags(f"train {method} seed 0")
        assert flags == ["--dataset.repo_id=local/door_v1_no_cameras", f"--dataset.root={copy}"], method
    assert "record demos without cameras" not in [
        j.name for j in plan(dataclasses.replace(cfg, policies=["act"]))
    ]

    # The copy is made (again) whenever it holds fewer episodes than the demos, into a fresh folder.
    job = jobs["record demos without cameras"]
    features = {  # cameras stored as videos (the recorder's default) or as images (`--use_videos=false`)
        "action": {"dtype": "float32"},
        "observation.images.front": {"dtype": "video"},
        "observation.images.front_depth": {"dtype": "image"},
    }
    for root, episodes in ((cfg.dataset, 3), (copy, 2)):
        (root / "meta").mkdir(parents=True)
        (root / "meta" / "info.json").write_text(
            json.dumps({"total_episodes": episodes, "features": features})
        )
    assert not job.done()
    command = job.command()
    assert not copy.exists()  # `lerobot-edit-dataset` writes into a new folder
    assert Path(command[0]).name == "lerobot-edit-dataset"
    assert command[1:] == [
        "--repo_id=local/door_v1",
        f"--root={cfg.dataset}",
        "--new_repo_id=local/door_v1_no_cameras",
        f"--new_root={copy}",
        "--operation.type=remove_feature",
        '--operation.feature_names=["observation.images.front", "observation.images.front_depth"]',
    ]
    (copy / "meta").mkdir(parents=True)
    (copy / "meta" / "info.json").write_text(json.dumps({"total_episodes": 3, "features": {}}))
    assert job.done()


def test_training_budgets_match_across_policies_in_each_preset():
    for preset in ("cpu", "paper"):
        cfg = BenchmarkConfig(preset=preset)
        budgets = {training_budget(cfg, METHODS[n]) == training_budget(
            cfg, METHODS["objectcentric_act"]) for n in ("act", "dp3")}  # fmt: skip
        assert budgets == {True}, preset


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"preset": "huge"}, "preset must be one of"),
        ({"policies": ["act", "ppo"]}, "policies must be a non-empty subset"),
        ({"variations": [0, 1]}, r"variations must be a non-empty subset of \[1, 2, 3, 4\]"),
        ({"seeds": []}, "seeds must not be empty"),
        ({"eval_robots": ["panda", "kuka"]}, r"eval_robots must be a subset of \['panda', 'ur5e'\]"),
        ({"eval_robots": ["ur5e"]}, "that includes 'panda'"),
    ],
)
def test_config_raises_error_naming_bad_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BenchmarkConfig(**kwargs)


def test_summary_is_mean_and_sample_std_over_seeds():
    rows = [
        {"method": "m", "seed": s, "variation": v, "pc_success": value}
        for (s, v), value in {(0, 1): 100.0, (1, 1): 50.0, (0, 2): 0.0, (1, 2): 50.0}.items()
    ]
    summary = summarise(rows, ["m"], [0, 1], [1, 2])["m"]
    assert summary["variation_1"]["mean"] == 75.0
    assert summary["variation_1"]["std"] == pytest.approx(35.3553, abs=1e-4)
    assert summary["average"]["per_seed"] == [50.0, 50.0] and summary["average"]["std"] == 0.0


def test_summary_covers_only_seeds_evaluated_on_every_variation():
    rows = [{"method": "m", "seed": 0, "variation": v, "pc_success": 100.0} for v in (1, 2)]
    rows.append({"method": "m", "seed": 1, "variation": 1, "pc_success": 0.0})
    rows.append({"method": "half", "seed": 0, "variation": 2, "pc_success": 50.0})
    summary = summarise(rows, ["m", "half"], [0, 1], [1, 2])
    assert list(summary) == ["m"] and summary["m"]["seeds"] == [0]
    assert summary["m"]["variation_1"]["per_seed"] == [100.0]


def _fake_eval_info(
    cfg: BenchmarkConfig, method: str, seed: int, variation: int, success: float, robot: str = "panda"
) -> None:
    path = cfg.eval_dir(METHODS[method], seed, variation, robot) / EVAL_INFO
    path.parent.mkdir(parents=True)
    overall = {"pc_success": success, "n_episodes": 20, "eval_s": 1.0}
    path.write_text(json.dumps({"overall": overall}))


def test_report_only_writes_partial_results_without_running_anything(tmp_path):
    cfg = BenchmarkConfig(
        output_dir=str(tmp_path), policies=["act", "dp3"], variations=[1, 2], report_only=True
    )
    with pytest.raises(FileNotFoundError, match=r"No eval_info\.json"):
        benchmark.run(cfg)
    for seed, variation, success in [(0, 1, 100.0), (0, 2, 50.0), (1, 1, 0.0), (1, 2, 0.0), (2, 1, 0.0)]:
        _fake_eval_info(cfg, "act", seed, variation, success)
    results = benchmark.run(cfg)
    assert results["this_run"] == [] and not (tmp_path / COMMAND_LOG).exists()
    assert list(results["summary"]) == ["act"] and results["summary"]["act"]["seeds"] == [0, 1]
    assert results["summary"]["act"]["average"]["per_seed"] == [75.0, 0.0]
    assert "act seed 2 variation 2" in results["missing"] and "dp3 seed 0 variation 1" in results["missing"]
    table = (tmp_path / "table.md").read_text()
    assert "| 37.5 ± 53.0 | 0, 1 |" in table
    # Grouped for reading: a seed with nothing done is named once, a partial one by what it lacks.
    assert "Not evaluated yet: act seed 2: panda variation 2; dp3 seeds 0, 1, 2." in table
    assert (tmp_path / "success.png").stat().st_size > 0
    assert results["settings"]["amp"] is False and "(mixed precision)" not in table


def test_plan_evaluates_the_panda_trained_checkpoints_on_the_ur5e_without_retraining(tmp_path):
    cfg = BenchmarkConfig(
        output_dir=str(tmp_path),
        policies=["act", "objectcentric_act_oracle_contact"],
        seeds=[0],
        eval_robots=["panda", "ur5e"],
    )
    jobs = {job.name: job for job in plan(cfg)}
    trainings = [n for n in jobs if n.startswith("train ")]
    assert trainings == ["train act seed 0", "train objectcentric_act seed 0"]
    assert len([n for n in jobs if n.startswith("eval ")]) == 2 * 2 * 4
    panda = jobs["eval act seed 0 variation 2"].command()
    ur5e = jobs["eval act seed 0 ur5e variation 2"].command()
    assert not any(flag.startswith("--env.robot") for flag in panda)  # the commands of earlier runs
    # The same checkpoint, variation, seeds and episodes, only the arm and the folder differ.
    assert [flag for flag in ur5e if flag != "--env.robot=ur5e"][:-1] == panda[:-1]
    assert panda[-1] == f"--output_dir={tmp_path / 'eval' / 'act' / 'seed0' / 'variation2'}"
    assert ur5e[-1] == f"--output_dir={tmp_path / 'eval' / 'act' / 'seed0' / 'ur5e' / 'variation2'}"
    oracle = jobs["eval objectcentric_act_oracle_contact seed 0 ur5e variation 4"]
    assert "--env.robot=ur5e" in oracle.command() and "--policy.contact_source=oracle" in oracle.command()


def test_report_gives_each_evaluated_arm_its_summary_table_and_panel(tmp_path):
    cfg = BenchmarkConfig(
        output_dir=str(tmp_path),
        policies=["act", "dp3"],
        seeds=[0],
        variations=[1, 2],
        eval_robots=["panda", "ur5e"],
        report_only=True,
    )
    for method, robot, successes in [
        ("act", "panda", (100.0, 50.0)),
        ("dp3", "panda", (100.0, 0.0)),
        ("act", "ur5e", (40.0, 10.0)),
        ("dp3", "ur5e", (30.0,)),  # variation 2 still running
    ]:
        for variation, success in zip(cfg.variations, successes, strict=False):
            _fake_eval_info(cfg, method, 0, variation, success, robot)
    results = benchmark.run(cfg)
    assert results["summary"] == results["summary_by_robot"]["panda"]
    assert list(results["summary"]) == ["act", "dp3"]
    assert list(results["summary_by_robot"]["ur5e"]) == ["act"]
    assert results["summary_by_robot"]["ur5e"]["act"]["average"]["per_seed"] == [25.0]
    assert results["missing"] == ["dp3 seed 0 ur5e variation 2"]
    table = (tmp_path / "table.md").read_text()
    assert "Not evaluated yet: dp3 seed 0: ur5e variation 2." in table
    panda_part, ur5e_part = table.split("## Evaluated on the UR5e (trained on Panda demonstrations)")
    assert "| 75.0 ± 0.0 | 0 |" in panda_part and "| 50.0 ± 0.0 | 0 |" in panda_part
    ur5e_table = ur5e_part.split("## Training budgets")[0]
    ur5e_rows = [line for line in ur5e_table.splitlines() if line.startswith("| ")]
    assert ur5e_rows[1:] == [f"| {METHODS['act'].label} | 40.0 ± 0.0 | 10.0 ± 0.0 | 25.0 ± 0.0 | 0 |"]
    two_panels = Image.open(tmp_path / "success.png").size

    # Panda only (the default) on the same folder: the results of before, one panel.
    panda_only = benchmark.run(dataclasses.replace(cfg, eval_robots=["panda"]))
    assert panda_only["summary"] == results["summary"] and panda_only["missing"] == []
    assert "UR5e" not in (tmp_path / "table.md").read_text()
    one_panel = Image.open(tmp_path / "success.png").size
    assert two_panels == (one_panel[0], 2 * one_panel[1])


def test_time_left_averages_finished_jobs_of_the_same_key():
    done = [Job("eval", f"e{i}", lambda: True, list, "eval/a") for i in range(2)]
    done[0].duration_s, done[1].duration_s = 60.0, 120.0
    pending = [Job("eval", "e3", lambda: False, list, "eval/a")]
    assert time_left(pending, done) == "~1m30s left"
    pending.append(Job("train", "t", lambda: False, list, "train/a"))
    assert time_left(pending, done) == "~1m30s left + 1 job(s) of kinds not yet timed"
    assert time_left(pending[1:], done) == "1 job(s) left, none of a kind timed yet"
    assert time_left([], done) == "no job left"


def _tiny(out: Path, **kwargs) -> BenchmarkConfig:
    return BenchmarkConfig(preset="tiny", output_dir=str(out), **{"policies": ["act", "dp3"], **kwargs})


def _eval_infos(out: Path) -> dict[tuple[str, int], dict]:
    return {
        (p.parts[-4], int(p.parts[-2].removeprefix("variation"))): json.loads(p.read_text())
        for p in sorted(out.glob(f"eval/*/seed0/variation*/{EVAL_INFO}"))
    }


@pytest.mark.slow
@pytest.mark.xdist_group("tiny_benchmark")  # shares the recorded demos with the other tests of the group
@pytest.mark.timeout(1200)  # with the shared benchmark's run when it comes first, beside another worker
def test_tiny_benchmark_writes_results_reuses_finished_work_and_resumes(
    tmp_path, monkeypatch, tiny_objectcentric_benchmark
):
    dataset, other_run = tiny_objectcentric_benchmark  # the same preset and seed: the same demos
    out = tmp_path / "bench"
    cfg = _tiny(out, variations=[1, 2], dataset_root=str(dataset))
    results = benchmark.run(cfg)

    # Every file exists and parses; the numbers are those of the eval_info.json files.
    for name in ("results.json", "table.md", "success.png", "speed.json", COMMAND_LOG):
        assert (out / name).stat().st_size > 0, name
    assert json.loads((out / "results.json").read_text()) == json.loads(json.dumps(results))
    infos = _eval_infos(out)
    assert sorted(infos) == [("act", 1), ("act", 2), ("dp3", 1), ("dp3", 2)]
    for (method, variation), info in infos.items():
        entry = results["summary"][method][f"variation_{variation}"]
        assert entry["per_seed"] == [info["overall"]["pc_success"]]
        assert info["overall"]["n_episodes"] == 1
    table = (out / "table.md").read_text()
    for method in ("act", "dp3"):
        stats = results["summary"][method]["average"]
        assert (
            f"| {METHODS[method].label} |" in table and f"{stats['mean']:.1f} ± {stats['std']:.1f}" in table
        )
    assert "from scratch" in table and set(results["speed"]["policies"]) == {"act", "dp3"}
    assert all(
        s["chunk_ms"] > 0 and s["control_steps_per_s"] > 0 for s in results["speed"]["policies"].values()
    )
    # Two jobs at a time (the tiny preset's `local_jobs`), each after the jobs it needs, the timing last.
    ran = [json.loads(line) for line in (out / COMMAND_LOG).read_text().splitlines()]
    order = [r["job"] for r in ran]
    assert sorted(r["kind"] for r in ran) == sorted(
        ["record"] + ["train", "curves", "eval", "eval"] * 2 + ["speed"]
    )
    assert results["this_run"][0] == {"job": "record 2 demos", "kind": "record", "status": "reused"}
    # DP3 trained on the copy of the demos without cameras that the other run made (ACT on the demos).
    assert {"job": "record demos without cameras", "kind": "record", "status": "reused"} in results[
        "this_run"
    ]
    copy = cfg.camera_free_dataset
    # commands.jsonl names the paths from the results folder, as everything in it does.
    train_dp3 = next(r["command"] for r in ran if r["job"] == "train dp3 seed 0")
    assert f"--dataset.root={os.path.relpath(copy, out)}" in train_dp3
    train_act = next(r["command"] for r in ran if r["job"] == "train act seed 0")
    assert f"--dataset.root={os.path.relpath(dataset, out)}" in train_act
    info, copy_info = (json.loads((root / "meta" / "info.json").read_text()) for root in (dataset, copy))
    assert camera_keys(dataset) and not camera_keys(copy)
    assert copy_info["total_frames"] == info["total_frames"] and set(copy_info["features"]) == {
        k for k in info["features"] if k not in camera_keys(dataset)
    }
    for method in ("act", "dp3"):
        trained = order.index(f"train {method} seed 0")
        assert trained < order.index(f"curves {method} seed 0")
        assert order.index("record 1 validation demos") < order.index(f"curves {method} seed 0")
        assert all(trained < order.index(f"eval {method} seed 0 variation {v}") for v in (1, 2))
    assert order[-1] == "inference speed"
    by_kind = {r["kind"]: r for r in ran}
    assert by_kind["train"]["command"][0].endswith("lerobot-train")
    assert by_kind["eval"]["command"][0].endswith("lerobot-eval")
    # The held-out demos have their own seeds; each training has its curves, listed in results.json.
    records = {r["job"]: r["command"] for r in ran}
    recorded = [json.loads(line) for line in (other_run / COMMAND_LOG).read_text().splitlines()]
    assert "--seed=0" in next(r["command"] for r in recorded if r["job"] == "record 2 demos")
    assert "--seed=50000" in records["record 1 validation demos"]
    assert results["curves"] == ["curves/act_seed0.png", "curves/dp3_seed0.png"]
    for method in ("act", "dp3"):
        numbers = json.loads((out / f"curves/{method}_seed0.json").read_text())
        assert list(numbers["validation"]) == ["2"] and numbers["validation_frames"] > 0

    # A second run launches nothing.
    mtimes = {p: p.stat().st_mtime for p in out.glob(f"eval/**/{EVAL_INFO}")}
    again = benchmark.run(cfg)
    assert {r["status"] for r in again["this_run"]} == {"reused"}
    assert len((out / COMMAND_LOG).read_text().splitlines()) == len(ran)
    assert {p: p.stat().st_mtime for p in mtimes} == mtimes

    # A longer budget resumes the training from its checkpoint and redoes only the stale evaluations.
    tiny = benchmark_config.PRESETS["tiny"]
    longer = tuple(f if not f.startswith("--steps=") else "--steps=3" for f in tiny.train_overrides)
    monkeypatch.setitem(benchmark_config.PRESETS, "tiny", dataclasses.replace(tiny, train_overrides=longer))
    resumed = benchmark.run(
        _tiny(out, policies=["dp3"], variations=[1], measure_speed=False, dataset_root=str(dataset))
    )
    statuses = {r["job"]: r["status"] for r in resumed["this_run"]}
    assert statuses == {
        "record 2 demos": "reused",
        "record 1 validation demos": "reused",
        "record demos without cameras": "reused",
        "train dp3 seed 0": "ran",
        "curves dp3 seed 0": "ran",
        "eval dp3 seed 0 variation 1": "ran",
    }
    train_command = next(r["command"] for r in resumed["this_run"] if r["kind"] == "train")
    assert "--resume=true" in train_command and "--steps=3" in train_command
    assert checkpoint_step(cfg.train_dir(METHODS["dp3"], 0)) == 3


# What LeRobot's console scripts write (datasets, checkpoints, eval_info.json with its videos) and their raw
# console logs: not the benchmark's files, and never committed with a results folder.
LEROBOT_OUTPUTS = {"dataset", "dataset_no_cameras", "val_dataset", "train", "eval", "logs"}


@pytest.mark.slow
@pytest.mark.xdist_group("tiny_benchmark")  # reads the shared run
def test_moved_results_folder_reports_with_no_absolute_path(tmp_path, tiny_objectcentric_benchmark):
    dataset, ran_in = tiny_objectcentric_benchmark
    moved = tmp_path / "elsewhere" / "bench"
    shutil.copytree(ran_in, tmp_path / "copy", symlinks=True)
    moved.parent.mkdir()
    shutil.move(tmp_path / "copy", moved)
    kwargs = {"policies": ["objectcentric_act"], "variations": [1], "dataset_root": str(dataset)}
    results = benchmark.run(_tiny(moved, report_only=True, **kwargs))

    texts = {
        path: path.read_text()
        for path in moved.rglob("*")
        if path.is_file()
        and path.relative_to(moved).parts[0] not in LEROBOT_OUTPUTS
        and path.suffix != ".png"
    }
    assert {"results.json", "table.md", "speed.json", "speed_spec.json", COMMAND_LOG} <= {
        p.relative_to(moved).as_posix() for p in texts
    } and "curves/objectcentric_act_seed0.json" in {p.relative_to(moved).as_posix() for p in texts}
    forbidden = [
        str(ran_in.parent),
        str(moved),
        str(Path(sys.executable).parent),
        str(Path.home()),
        str(Path.cwd()),
    ]
    for path, text in texts.items():
        assert not [f for f in forbidden if f in text], path
        assert not ABSOLUTE_PATH.findall(text), (path, ABSOLUTE_PATH.findall(text)[:3])
    # The relative paths name the moved folder's own files.
    assert (moved / results["evaluations"][0]["eval_info"]).is_file()
    assert all((moved / curve).is_file() for curve in results["curves"])
    assert all((moved / c["log"]).is_file() for c in results["commands"])
    assert (moved / results["speed"]["policies"]["objectcentric_act"]["checkpoint"]).is_dir()
    footer = json.loads((moved / "curves" / "objectcentric_act_seed0.json").read_text())["footer"]
    assert footer.startswith("train/objectcentric_act/seed0 | ")


def test_amp_trains_every_method_in_mixed_precision_and_is_refused_without_bfloat16_units(
    tmp_path, monkeypatch
):
    monkeypatch.setattr(benchmark_config, "has_native_bfloat16", lambda device: True)
    for amp in (False, True):
        jobs = plan(BenchmarkConfig(output_dir=str(tmp_path), seeds=[0], amp=amp))
        trainings = [job for job in jobs if job.kind == "train"]
        assert len(trainings) == 4
        for job in trainings:
            assert ("--policy.use_amp=true" in job.command()) == amp, job.name
        evaluations = [job.command() for job in jobs if job.kind == "eval"]
        assert evaluations and all(("--policy.use_amp=false" in command) == amp for command in evaluations)
    monkeypatch.setattr(benchmark_config, "has_native_bfloat16", lambda device: False)
    with pytest.raises(ValueError, match="amp=true trains in bfloat16, which this CPU has no units for"):
        BenchmarkConfig(amp=True)
    assert BenchmarkConfig(preset="paper", amp=True).amp  # CUDA: float16 autocast, not this CPU's units
    monkeypatch.setattr(benchmark_config, "has_native_bfloat16", lambda device: True)
    cfg = BenchmarkConfig(
        output_dir=str(tmp_path), policies=["act"], variations=[1], report_only=True, amp=True
    )
    _fake_eval_info(cfg, "act", 0, 1, 100.0)
    assert benchmark.run(cfg)["settings"]["amp"] is True
    assert "device `cpu` (mixed precision)" in (tmp_path / "table.md").read_text()


def test_demo_defaults_are_the_readme_main_job_and_stay_overridable(capsys):
    cfg = draccus.parse(DemoConfig, args=[])
    assert (cfg.preset, cfg.policies, cfg.seed_list(), cfg.out) == (
        "cpu",
        ["objectcentric_act"],
        [0],
        Path("outputs/demo"),
    )
    assert draccus.parse(DemoConfig, args=["--seeds=[1, 2]"]).seed_list() == [1, 2]
    with pytest.raises(SystemExit) as exit_info:  # --help used to fail on the defaults passed as flags
        draccus.parse(DemoConfig, args=["--help"])
    assert exit_info.value.code == 0 and "--seeds" in capsys.readouterr().out


def test_plan_gives_every_job_the_jobs_it_needs_and_multi_gpu_trainings_use_accelerate(tmp_path):
    cfg = BenchmarkConfig(preset="paper", output_dir=str(tmp_path), seeds=[0, 1], train_gpus=4)
    jobs = {job.name: job for job in plan(cfg)}
    trainings = [name for name in jobs if name.startswith("train ")]
    assert jobs["record demos without cameras"].after == ("record 40 demos",)
    for name in trainings:  # only ACT reads the videos
        demos = "record 40 demos" if name.startswith("train act ") else "record demos without cameras"
        assert jobs[name].after == (demos,), name
    assert jobs["eval objectcentric_act_oracle_contact seed 1 variation 2"].after == (
        "train objectcentric_act seed 1",
    )
    assert set(jobs["inference speed"].after) == set(trainings)
    assert jobs["curves act seed 1"].after == ("train act seed 1", "record 3 validation demos")
    command = jobs["train act seed 0"].command()
    assert Path(command[0]).name == "accelerate"
    assert command[1:4] == ["launch", "--multi_gpu", "--num_processes=4"]
    assert Path(command[4]).name == "lerobot-train"
    with pytest.raises(ValueError, match="launcher must be one of"):
        BenchmarkConfig(launcher="kubernetes")


def _file_job(name: str, out: Path, after: tuple[str, ...] = (), fail: bool = False) -> Job:
    """A job that writes `out/<name>` once the files of the jobs it needs exist (and fails when asked)."""
    needs = [str(out / n) for n in after]
    code = f"import pathlib, sys; assert all(pathlib.Path(p).exists() for p in {needs!r}); "
    code += f"pathlib.Path({str(out / name)!r}).write_text('x'); sys.exit({int(fail)})"
    return Job("eval", name, (out / name).exists, lambda: [sys.executable, "-c", code], after=after)


def _meeting_job(name: str, other: str, out: Path) -> Job:
    """A job that says it started, then waits (at most 30 s) for job `other` to say so: both succeed only
    when they run at the same time."""
    code = (
        "import pathlib, sys, time; out = pathlib.Path(sys.argv[1]); "
        f"(out / '{name}.started').write_text('x'); deadline = time.time() + 30\n"
        f"while not (out / '{other}.started').exists():\n"
        "    if time.time() > deadline: sys.exit(1)\n"
        "    time.sleep(0.05)\n"
        f"(out / '{name}').write_text('x')"
    )
    return Job("eval", name, (out / name).exists, lambda: [sys.executable, "-c", code, str(out)])


def test_local_launcher_runs_independent_jobs_side_by_side(tmp_path):
    jobs = [_meeting_job("b", "c", tmp_path), _meeting_job("c", "b", tmp_path)]
    jobs.append(_file_job("d", tmp_path, after=("b", "c")))
    records = LocalLauncher(max_jobs=2, poll_s=0.05).run(jobs, tmp_path, {})
    assert [(r["job"], r["status"]) for r in records] == [("b", "ran"), ("c", "ran"), ("d", "ran")]
    logged = [json.loads(line) for line in (tmp_path / COMMAND_LOG).read_text().splitlines()]
    assert [r["job"] for r in logged][-1] == "d"
    assert all(datetime.fromisoformat(r["finished"]).tzinfo is not None for r in logged)


def test_progress_bar_shows_the_count_and_the_estimate_of_the_same_moment(tmp_path, capsys):
    # Two jobs of different kinds: after the first, one is left and none of its kind is timed; after
    # the second, none is left. No frame may show all jobs done beside an estimate of jobs to come.
    second = Job("train", "b", (tmp_path / "b").exists, _file_job("b", tmp_path).command, "train/b")
    jobs = [_file_job("a", tmp_path), second]
    LocalLauncher(max_jobs=1, poll_s=0.05).run(jobs, tmp_path, {})
    frames = [f for f in capsys.readouterr().err.replace("\r", "\n").splitlines() if " jobs [" in f]
    assert any("1/2 jobs" in f and "1 job(s) left" in f for f in frames)
    assert "2/2 jobs" in frames[-1] and "no job left" in frames[-1]
    assert not any("2/2 jobs" in f and "job(s) left" in f for f in frames)


def test_local_launcher_runs_a_job_marked_alone_with_no_other_beside_it(tmp_path):
    # b waits up to 30 s for c to start beside it (see `_meeting_job`); the timing job t, needed by
    # nothing and marked alone, may start only when no job runs, and nothing may start beside it (it looks
    # after 1 s, time for a job started with it to say so).
    probe = "import pathlib, sys, time; out = pathlib.Path(sys.argv[1]); time.sleep(1.0); "
    probe += "busy = sorted(p.stem for p in out.glob('*.started') if not (out / p.stem).exists()); "
    probe += "(out / 't').write_text(','.join(busy))"
    timing = Job("speed", "t", (tmp_path / "t").exists, lambda: [sys.executable, "-c", probe, str(tmp_path)])
    timing.alone = True
    jobs = [timing, _meeting_job("b", "c", tmp_path), _meeting_job("c", "b", tmp_path)]
    records = LocalLauncher(max_jobs=2, poll_s=0.05).run(jobs, tmp_path, {})
    assert [r["status"] for r in records] == ["ran"] * 3
    assert (tmp_path / "t").read_text() == ""  # b and c were not running while t ran
    ran = [json.loads(line)["job"] for line in (tmp_path / COMMAND_LOG).read_text().splitlines()]
    assert ran[0] == "t" and sorted(ran[1:]) == ["b", "c"]


def test_local_launcher_lets_running_jobs_finish_after_a_failure_and_starts_nothing_new(tmp_path):
    slow = "import pathlib, sys, time; time.sleep(1.0); pathlib.Path(sys.argv[1]).write_text('x')"
    jobs = [
        _file_job("a", tmp_path, fail=True),
        Job("eval", "s", (tmp_path / "s").exists, lambda: [sys.executable, "-c", slow, str(tmp_path / "s")]),
        _file_job("after_a", tmp_path, after=("a",)),
        _file_job("later", tmp_path),
    ]
    with pytest.raises(RuntimeError, match=r"a failed; log .*logs/a\.log") as failure:
        LocalLauncher(max_jobs=2, poll_s=0.05).run(jobs, tmp_path, {})
    assert "exit code 1" in str(failure.value.__cause__)
    ran = [json.loads(line)["job"] for line in (tmp_path / COMMAND_LOG).read_text().splitlines()]
    assert ran == ["s"]  # the job beside the failed one finished and was logged; nothing new started
    assert not (tmp_path / "after_a").exists() and not (tmp_path / "later").exists()
    with pytest.raises(ValueError, match="local_jobs must be >= 1"):
        LocalLauncher(max_jobs=0)


@pytest.mark.slow  # each submitit job is a fresh Python that imports the plugin
def test_submitit_launcher_runs_each_job_after_the_jobs_it_needs_and_reuses_results(tmp_path):
    (tmp_path / "a").write_text("x")  # already done: reused
    jobs = [
        _file_job("a", tmp_path),
        _file_job("b", tmp_path, after=("a",)),
        _file_job("c", tmp_path, after=("a",)),
        _file_job("d", tmp_path, after=("b", "c")),
    ]
    launcher = SubmititLauncher(SlurmConfig(poll_s=0.2), train_gpus=1, use_gpus=False, cluster="local")
    records = launcher.run(jobs, tmp_path, {"OMP_NUM_THREADS": "1"})
    assert [(r["job"], r["status"]) for r in records] == [
        ("a", "reused"),
        ("b", "ran"),
        ("c", "ran"),
        ("d", "ran"),
    ]
    ran = [json.loads(line)["job"] for line in (tmp_path / COMMAND_LOG).read_text().splitlines()]
    assert sorted(ran) == ["b", "c", "d"] and ran[-1] == "d"
    assert (tmp_path / "logs" / "d.log").read_text().startswith(sys.executable)
    with pytest.raises(RuntimeError, match=r"e failed \(job .*\); log .*logs/e\.log"):
        launcher.run([_file_job("e", tmp_path, fail=True)], tmp_path, {})


def _result_files(out: Path) -> dict:
    """What a benchmark run leaves that does not depend on when and where it ran."""
    results = json.loads((out / "results.json").read_text())
    table = [line for line in (out / "table.md").read_text().splitlines() if line.startswith("| ")]
    return {
        "summary": results["summary"],
        "settings": {k: v for k, v in results["settings"].items() if k != "dataset"},
        "table": table[: len(results["summary"]) + 2],  # the success rows (speed and durations differ)
        "evaluations": {k: v["overall"]["pc_success"] for k, v in _eval_infos(out).items()},
        "files": sorted(
            str(p.relative_to(out))
            for p in out.rglob("*")
            if p.is_file()
            and "submitit" not in p.relative_to(out).parts
            # The submitit run reuses the dataset the local run recorded, so only the local one logs it.
            and not p.name.startswith("record_")
        ),
        "speed": sorted(json.loads((out / "speed.json").read_text())["policies"]),
    }


@pytest.mark.slow
@pytest.mark.xdist_group("tiny_benchmark")  # shares the local run with the other tests of the group
@pytest.mark.timeout(1800)  # two benchmark runs; each submitit job is a fresh Python
def test_tiny_benchmark_through_submitit_gives_the_results_of_the_local_launcher(
    tmp_path, tiny_objectcentric_benchmark
):
    dataset, local = tiny_objectcentric_benchmark
    kwargs = {"policies": ["objectcentric_act"], "variations": [1], "dataset_root": str(dataset)}
    launcher = SubmititLauncher(SlurmConfig(poll_s=0.5), train_gpus=1, use_gpus=False, cluster="local")
    results = benchmark.run(_tiny(tmp_path / "submitit", **kwargs), launcher=launcher)
    assert [(r["kind"], r["status"]) for r in results["this_run"]] == [
        ("record", "reused"),  # the dataset the local run recorded
        ("record", "ran"),  # the held-out demos live in each results folder
        ("record", "reused"),  # the copy of the demos without cameras, beside them
        ("train", "ran"),
        ("curves", "ran"),
        ("eval", "ran"),
        ("speed", "ran"),
    ]
    assert _result_files(tmp_path / "submitit") == _result_files(local)
    assert (tmp_path / "submitit" / "logs" / "submitit").is_dir()


def test_slurm_resources_per_kind_of_job(tmp_path):
    cfg = BenchmarkConfig(preset="paper", output_dir=str(tmp_path), seeds=[0], train_gpus=4)
    jobs = {job.kind: job for job in plan(cfg)}
    slurm = SlurmConfig(partition="gpu", gpus_per_job=2, cpus_per_job=6, time_min=90)
    on_gpus = SubmititLauncher(slurm, train_gpus=4, use_gpus=True)
    assert on_gpus._resources(jobs["train"]) == {
        "name": "train_objectcentric_act_base_frame_seed_0",
        "timeout_min": 90,
        "cpus_per_task": 6,
        "nodes": 1,
        "tasks_per_node": 1,
        "gpus_per_node": 4,
        "slurm_partition": "gpu",
    }
    assert on_gpus._resources(jobs["eval"])["gpus_per_node"] == 2
    assert "gpus_per_node" not in on_gpus._resources(jobs["record"])
    on_cpus = SubmititLauncher(slurm, train_gpus=4, use_gpus=False)
    assert all("gpus_per_node" not in on_cpus._resources(job) for job in jobs.values())


def test_env_knobs_reach_every_recording_and_evaluation_and_name_the_results_folder(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # default results folders, relative to the working directory
    sensing = ["--env.cloud_source=mask", "--env.depth_noise=none"]
    args = [
        "--policies=[act,dp3,objectcentric_act_oracle_contact]",
        "--seeds=[0]",
        "--eval_robots=[panda,ur5e]",
    ]
    cfg = env_args.parse_args(BenchmarkConfig, [*args, *sensing], env_types=["door"])
    plain = env_args.parse_args(BenchmarkConfig, args, env_types=["door"])
    assert cfg.out == Path("outputs/benchmark/cpu_cloud_source-mask_depth_noise-none")
    assert plain.out == Path("outputs/benchmark/cpu") and plain.env_knobs == {}
    jobs, before = plan(cfg), {job.name: job for job in plan(plain)}
    records = [job for job in jobs if job.kind == "record" and "without cameras" not in job.name]
    evals = [job for job in jobs if job.kind == "eval"]
    assert len(records) == 2 and len(evals) == 3 * 2 * 4
    for job in records + evals:
        command = job.command()
        assert set(sensing) <= set(command), job.name
        # The same command as without the knobs, in the new results folder, plus the sensing.
        old = [
            arg.replace("outputs/benchmark/cpu_cloud_source-mask_depth_noise-none", "outputs/benchmark/cpu")
            for arg in command
            if arg not in sensing
        ]
        assert old == before[job.name].command(), job.name
    oracle = next(job for job in evals if "oracle" in job.name).command()
    assert oracle.index("--env.cloud_source=mask") < oracle.index("--env.obs_contact_label=true")
    speed = next(job for job in jobs if job.kind == "speed")
    assert speed.alone and benchmark.speed_spec(cfg, [METHODS["dp3"]])["policies"]["dp3"]["env"] == {
        "cloud_source": "mask", "depth_noise": "none", "variation": 1, "obs_type": "clouds"
    }  # fmt: skip
    # Another knob (a tuple) names the folder as the sweep's do.
    scaled = env_args.parse_args(BenchmarkConfig, ["--env.door_xy=[0.6,0.1]"], env_types=["door"])
    assert scaled.out == Path("outputs/benchmark/cpu_door_xy-[0.6,0.1]")
    assert "--env.door_xy=[0.6,0.1]" in plan(scaled)[0].command()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--env.cloud_sorce=crop"], r"--env\.cloud_sorce is not a knob"),
        (["--env.cloud_source=cropped"], r"cloud_source='cropped'"),
        (["--env.depth_noise=kinect"], r"depth_noise"),
        (["--env.variation=2"], r"env\.variation is set by the benchmark \(--variations"),
        (["--env.obs_type=state"], r"env\.obs_type is set by the benchmark"),
        (["--env.robot=ur5e"], r"env\.robot is set by the benchmark \(--eval_robots"),
    ],
)
def test_bad_env_knob_of_the_benchmark_gets_an_error_naming_it(args, match):
    with pytest.raises(ValueError, match=match):
        env_args.parse_args(BenchmarkConfig, args, env_types=["door"])
