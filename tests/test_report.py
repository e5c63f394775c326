"""The benchmark's results files name paths relative to the results folder, not the machine that ran them."""

import json
import sys
from pathlib import Path

import numpy as np

from lerobot_objectcentric.benchmark import run as benchmark
from lerobot_objectcentric.benchmark.config import METHODS, BenchmarkConfig
from lerobot_objectcentric.benchmark.jobs import COMMAND_LOG, EVAL_INFO
from lerobot_objectcentric.benchmark.paths import recorded_results_folders, relative_paths
from lerobot_objectcentric.benchmark.report import busy_hours, compare_table, main, relocate
from lerobot_objectcentric.env_config import DoorEnv


def test_relative_paths_strips_the_results_folder_and_the_script_folder(tmp_path):
    out = tmp_path / "bench"
    script = str(Path(sys.executable).parent / "lerobot-eval")
    value = {"cmd": [script, f"--output_dir={out}/eval/x", f"--policy.path={out.resolve()}/train"], "n": 3}
    assert relative_paths(value, out) == {
        "cmd": ["lerobot-eval", "--output_dir=eval/x", "--policy.path=train"],
        "n": 3,
    }
    assert relative_paths(str(out), out) == "."


def test_relative_paths_names_shipped_configs_of_any_checkout(tmp_path):
    shipped = "/elsewhere/checkout/configs/objectcentric_act_cpu.json"
    assert (
        relative_paths(f"--config_path={shipped}", tmp_path)
        == "--config_path=configs/objectcentric_act_cpu.json"
    )
    # Any other absolute path is written from the results folder, so nothing names the machine's folders.
    out = tmp_path / "bench"
    mine = tmp_path / "me" / "mine.json"
    assert relative_paths(f"--config_path={mine}", out) == "--config_path=../me/mine.json"
    assert relative_paths(["/x/.venv/bin/lerobot-eval", "https://hf.co/a/b", "100 / 100"], out) == [
        "lerobot-eval",
        "https://hf.co/a/b",
        "100 / 100",
    ]


def test_recorded_results_folder_is_read_from_the_benchmark_sub_folders_it_names():
    commands = {
        "command": ["lerobot-eval", "--policy.path=/old/run/train/act/seed0/checkpoints/last"],
        "log": "outputs/run/logs/eval_act.log",
        "dataset": "/data/train/door",  # a folder named train/ that is not the benchmark's
    }
    assert recorded_results_folders(commands) == ["outputs/run", "/old/run"]
    assert recorded_results_folders({"eval_info": "eval/act/seed0/variation1/eval_info.json"}) == []


def _one_evaluation(out: Path) -> tuple[BenchmarkConfig, Path]:
    """A report-only config of one DP3 evaluation, and the `eval_info.json` written for it."""
    cfg = BenchmarkConfig(output_dir=str(out), policies=["dp3"], variations=[1], seeds=[0], report_only=True)
    path = cfg.eval_dir(METHODS["dp3"], 0, 1) / EVAL_INFO
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"overall": {"pc_success": 50.0, "n_episodes": 2, "eval_s": 1.0}}))
    return cfg, path


def test_results_json_holds_no_absolute_path_of_the_run(tmp_path):
    out = tmp_path / "bench"
    cfg, path = _one_evaluation(out)
    command = [str(Path(sys.executable).parent / "lerobot-eval"), f"--output_dir={path.parent}"]
    (out / COMMAND_LOG).write_text(
        json.dumps({"job": "eval", "command": command, "log": f"{out}/logs/e.log"}) + "\n"
    )
    benchmark.run(cfg)
    text = (out / "results.json").read_text()
    assert str(tmp_path) not in text and str(Path(sys.executable).parent) not in text
    results = json.loads(text)
    assert results["evaluations"][0]["eval_info"] == "eval/dp3/seed0/variation1/eval_info.json"
    assert results["settings"]["dataset"] == "dataset"
    assert results["commands"][0]["command"] == ["lerobot-eval", "--output_dir=eval/dp3/seed0/variation1"]


def test_table_sums_the_time_of_the_jobs_that_ran_by_kind_and_method(tmp_path):
    out = tmp_path / "bench"
    cfg, _ = _one_evaluation(out)
    log = [
        ("record 40 demos", "record", "ran", 360.0, "10:06"),
        ("train dp3 seed 0", "train", "ran", 3600.0, "11:06"),
        ("train dp3 seed 1", "train", "ran", 1800.0, "10:36"),  # side by side with seed 0
        ("eval dp3 seed 0 variation 1", "eval", "ran", 9999.0, None),  # run again below: not counted
        ("eval dp3 seed 0 variation 1", "eval", "ran", 720.0, "11:18"),
        ("eval dp3 seed 0 variation 1", "eval", "reused", 0.0, None),  # reused: took no time
    ]
    records = [
        {"job": job, "kind": kind, "status": status, "duration_s": s, "command": [], "log": ""}
        | ({"finished": f"2026-12-16T{end}:00+00:00"} if end else {})
        for job, kind, status, s, end in log
    ]
    (out / COMMAND_LOG).write_text("".join(json.dumps(record) + "\n" for record in records))
    benchmark.run(cfg)
    table = (out / "table.md").read_text().split("## Job time (`commands.jsonl`)")[1]
    rows = [line for line in table.splitlines() if line.startswith("| ")][1:]
    assert rows == [
        "| eval | dp3 | 1 | 0.20 |",
        "| record | - | 1 | 0.10 |",
        "| train | dp3 | 2 | 1.50 |",
        "| all | | 4 | 1.80 |",
    ]
    assert "Wall time while jobs ran: 1.30 h for 1.80 h of job time (1.38 jobs side by side" in table


def test_busy_hours_is_the_union_of_the_job_intervals():
    def ran(finished: str, duration_s: float) -> dict:
        return {"status": "ran", "finished": f"2026-12-16T{finished}+00:00", "duration_s": duration_s}

    # 10:00-11:00 and 10:30-11:30 overlap (1.5 h busy), 13:00-13:30 after an idle gap; the reused and
    # the untimed (older log) records do not count.
    commands = [
        ran("11:00:00", 3600.0),
        ran("11:30:00", 3600.0),
        ran("13:30:00", 1800.0),
        {"status": "reused"},
        {"status": "ran", "duration_s": 99.0},
    ]
    assert busy_hours(commands) == 2.0
    assert busy_hours([ran("12:00:00", 60.0)]) == 60.0 / 3600
    assert busy_hours(commands[3:]) is None


def test_relocate_rewrites_a_folder_made_elsewhere_with_relative_paths_and_the_same_numbers(tmp_path):
    from lerobot_objectcentric.visualize.curves import plot_curves

    folder = tmp_path / "copied"
    (folder / "curves").mkdir(parents=True)
    old = "/elsewhere/bench"
    results = {
        "summary": {"dp3": {"average": {"mean": 37.5, "per_seed": [25.0, 50.0]}}},
        "settings": {"dataset": "/elsewhere/data/door_v1"},
        "evaluations": [{"eval_info": f"{old}/eval/dp3/seed0/variation1/eval_info.json", "pc_success": 25.0}],
        "commands": [
            {"command": ["/venv/bin/lerobot-eval", f"--output_dir={old}/eval/dp3/seed0/variation1"]}
        ],
    }
    (folder / "results.json").write_text(json.dumps(results, indent=2))
    (folder / "speed.json").write_text(
        json.dumps({"policies": {"dp3": {"checkpoint": f"{old}/train/dp3/seed0"}}})
    )
    (folder / "table.md").write_text("| dp3 | 37.5 ± 17.7 |\n")
    train, validation = {"loss": [[1, 0.5], [2, 0.25]]}, {"2": {"loss": 0.3}}
    footer = f"{old}/train/dp3/seed0 | validation: local/door_val"
    (folder / "curves" / "dp3_seed0.json").write_text(
        json.dumps({"train": train, "validation": validation, "footer": footer})
    )
    plot_curves(train, {2: {"loss": 0.3}}, folder / "curves" / "dp3_seed0.png", footer)
    figure = (folder / "curves" / "dp3_seed0.png").read_bytes()

    changed = relocate(folder)
    assert sorted(p.relative_to(folder).as_posix() for p in changed) == [
        "curves/dp3_seed0.json", "curves/dp3_seed0.png", "results.json", "speed.json"
    ]  # fmt: skip
    for path in folder.rglob("*.json"):
        assert "/elsewhere" not in path.read_text() and "/venv" not in path.read_text(), path
    new = json.loads((folder / "results.json").read_text())
    assert new["summary"] == results["summary"]
    assert new["evaluations"][0] == {
        "eval_info": "eval/dp3/seed0/variation1/eval_info.json",
        "pc_success": 25.0,
    }
    assert new["settings"]["dataset"] == "../data/door_v1"
    assert new["commands"][0]["command"] == ["lerobot-eval", "--output_dir=eval/dp3/seed0/variation1"]
    assert (
        json.loads((folder / "speed.json").read_text())["policies"]["dp3"]["checkpoint"] == "train/dp3/seed0"
    )
    curves = json.loads((folder / "curves" / "dp3_seed0.json").read_text())
    assert curves["footer"] == "train/dp3/seed0 | validation: local/door_val"
    assert (curves["train"], curves["validation"]) == (train, validation)
    assert (folder / "curves" / "dp3_seed0.png").read_bytes() != figure  # drawn again with the new footer
    assert relocate(folder) == []  # nothing left to rewrite


def _results_folder(out: Path, successes: dict[str, list[float]], **env) -> Path:
    """A report-only results folder of per-method successes on variations 1 and 2 (seed 0) in env `env`."""
    cfg = BenchmarkConfig(
        output_dir=str(out), policies=list(successes), variations=[1, 2], seeds=[0], report_only=True,
        env=DoorEnv(**env),
    )  # fmt: skip
    for name, per_variation in successes.items():
        for variation, success in zip([1, 2], per_variation, strict=True):
            path = cfg.eval_dir(METHODS[name], 0, variation) / EVAL_INFO
            path.parent.mkdir(parents=True)
            overall = {"pc_success": success, "n_episodes": 2, "eval_s": 1.0}
            path.write_text(json.dumps({"overall": overall}))
    benchmark.run(cfg)
    return out


def test_compare_gives_what_each_method_loses_from_mask_to_crop_and_noise(tmp_path, capsys):
    mask = _results_folder(
        tmp_path / "mask",
        {"act": [100.0, 50.0], "dp3": [50.0, 50.0]},
        cloud_source="mask",
        depth_noise="none",
    )
    crop = _results_folder(tmp_path / "crop", {"act": [50.0, 0.0], "objectcentric_act": [100.0, 100.0]})
    settings = json.loads((crop / "results.json").read_text())["settings"]
    # crop + noise is the default: no knob set, and the sensing is recorded all the same.
    assert settings["env"] == {} and settings["sensing"] == {
        "cloud_source": "crop",
        "depth_noise": "realsense_d435",
    }
    mask_settings = json.loads((mask / "results.json").read_text())["settings"]
    assert mask_settings["env"] == mask_settings["sensing"] == {"cloud_source": "mask", "depth_noise": "none"}
    assert (
        "Env (every recording and evaluation): `cloud_source=crop, depth_noise=realsense_d435`."
        in (crop / "table.md").read_text()
    )
    output = tmp_path / "compare.md"
    capsys.readouterr()  # the two reports' own output
    main(["--compare", str(mask), str(crop), "--output", str(output)])
    table = output.read_text()
    assert table == capsys.readouterr().out
    assert (
        "from `cloud_source=mask, depth_noise=none` to `cloud_source=crop, depth_noise=realsense_d435`"
        in table
    )
    rows = {
        line.split(" | ")[0].removeprefix("| "): line for line in table.splitlines() if line.startswith("| ")
    }
    assert rows[METHODS["act"].label].endswith("| 75.0 ± 0.0 (0) | 25.0 ± 0.0 (0) | -50.0 | -50.0 (0) |")
    assert rows[METHODS["dp3"].label].endswith("| 50.0 ± 0.0 (0) | - | - | - |")  # not run with crop
    assert rows[METHODS["objectcentric_act"].label].endswith("| - | 100.0 ± 0.0 (0) | - | - |")
    assert "also differ" not in table


def test_compare_also_gives_the_change_on_the_seeds_both_runs_have():
    """Mask over seeds 0-2 and crop over seed 0 alone: the plain change mixes seeds, the shared one does not."""
    entry = lambda seeds, per_seed: {  # noqa: E731
        "seeds": seeds, "average": {"mean": float(np.mean(per_seed)), "std": 0.0, "per_seed": per_seed},
    }  # fmt: skip
    results = [
        {
            "settings": {"env": env},
            "methods": {"dp3": {"label": "DP3"}},
            "summary_by_robot": {"panda": {"dp3": e}},
        }
        for env, e in (
            ({}, entry([0, 1, 2], [43.75, 48.75, 48.75])),
            ({"cloud_source": "crop"}, entry([0], [37.5])),
        )
    ]
    row = next(line for line in compare_table(*results).splitlines() if line.startswith("| DP3"))
    assert row == "| DP3 | 47.1 ± 0.0 (0, 1, 2) | 37.5 ± 0.0 (0) | -9.6 | -6.2 (0) |"
