"""The benchmark's results folder: `results.json`, `table.md` (the paper's Table 4-1) and `success.png`
(the paper's Figure 4-3), built from the `eval_info.json` files that `lerobot-eval` wrote. Each arm of
`eval_robots` other than the training one (the Panda) gets its own table and panel: the same checkpoints
evaluated on another embodiment.

Means and standard deviations are over training seeds (sample std, ddof=1; 0 with one seed). The average
column is the mean over the evaluated variations, per seed, then over seeds. A seed counts for a method once
all its variations are evaluated; the others are listed as missing (a benchmark still running).

Paths in these files are relative to the results folder (`paths.relative_paths`). A folder written elsewhere or
by older code is rewritten so with `python -m lerobot_objectcentric.benchmark.report --relocate FOLDER`.

On MetaWorld (`--env.type=metaworld_pointcloud`) the columns are the tasks instead of the variations: each row of
`evaluations` names its `task`, the summary's entries are keyed by task name, and `settings` holds `tasks`,
`env_type` and `train_robot` (the Sawyer) instead of `variations`.

Two results folders of different sensing (`--env.cloud_source`, `--env.depth_noise`, recorded in
`results.json`'s settings) are compared with `... report --compare BASE OTHER [--output FILE]`: what each
method loses from one to the other (`compare_table`).
"""

import datetime as dt
import itertools
import json
import os
import platform
from pathlib import Path

import numpy as np

from lerobot_objectcentric.benchmark.config import (
    METAWORLD,
    METHODS,
    TRAIN_ROBOT,
    BenchmarkConfig,
    training_budget,
)
from lerobot_objectcentric.benchmark.jobs import COMMAND_LOG, EVAL_INFO
from lerobot_objectcentric.benchmark.paths import recorded_results_folders, relative_paths

# The paper's Table 4-1 (average %) and section 4.2 (ours per variation).
PAPER = {
    "act": {"average": 30.0},
    "dp3": {"average": 15.0},
    "objectcentric_act": {"variation_1": 100.0, "variation_2": 100.0, "variation_3": 100.0,
                          "variation_4": 80.0, "average": 95.0},
}  # fmt: skip
PAPER_FPS = 9.68
SCRATCH_NOTE = "ACT's ResNet18 is trained from scratch (no pretrained ImageNet weights offline)."
ARM_NAMES = {
    "panda": "Panda",
    "ur5e": "UR5e",
    "sawyer": "Sawyer",
}  # how `gym_door.robots.ROBOTS` are written in titles


def machine() -> dict:
    """Where the numbers were measured."""
    import lerobot
    import torch

    cpu = platform.processor() or platform.machine()
    model = Path("/proc/cpuinfo")
    if model.exists():
        names = [
            line.split(":", 1)[1].strip() for line in model.read_text().splitlines() if "model name" in line
        ]
        cpu = names[0] if names else cpu
    return {
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
        "torch": torch.__version__,
        "lerobot": lerobot.__version__,
        "python": platform.python_version(),
    }


def _stats(values: list[float]) -> dict:
    return {
        "mean": float(np.mean(values)),
        "std": float(np.std(values, ddof=1)) if len(values) > 1 else 0.0,
        "per_seed": values,
    }


def column_key(axis: str, value: int | str) -> str:
    """The key of a column in a summary entry: `variation_<V>` (the door) or the MetaWorld task's name."""
    return f"variation_{value}" if axis == "variation" else str(value)


def columns(settings: dict) -> tuple[str, list]:
    """The axis of a results folder's columns ("variation" or "task") and their values."""
    return ("task", settings["tasks"]) if "tasks" in settings else ("variation", settings["variations"])


def _column_label(axis: str, value: int | str) -> str:
    return f"variation {value}" if axis == "variation" else str(value)


def train_robot(results: dict) -> str:
    """The arm of the demonstrations (a results folder written before MetaWorld names none: the Panda)."""
    return results["settings"].get("train_robot", TRAIN_ROBOT)


def collect_evaluations(cfg: BenchmarkConfig) -> tuple[list[dict], list[str]]:
    """One row per (method, seed, arm, column) from its `eval_info.json`, and the evaluations missing."""
    rows, missing = [], []
    for name in cfg.policies:
        for seed in cfg.seed_list():
            for robot, column in itertools.product(cfg.eval_robots, cfg.columns):
                path = cfg.eval_dir(METHODS[name], seed, column, robot) / EVAL_INFO
                if not path.exists():
                    missing.append(cfg.eval_name(name, seed, column, robot))
                    continue
                overall = json.loads(path.read_text())["overall"]
                rows.append(
                    {
                        "method": name,
                        "robot": robot,
                        "seed": seed,
                        cfg.axis: column,
                        "pc_success": overall["pc_success"],
                        "n_episodes": overall["n_episodes"],
                        "eval_s": overall["eval_s"],
                        "eval_info": str(path.relative_to(cfg.out)),
                    }
                )
    return rows, missing


def summarise(
    rows: list[dict], methods: list[str], seeds: list[int], variations: list, axis: str = "variation"
) -> dict:
    """Per method: success % per variation (or MetaWorld task, `axis="task"`) and on average, as mean, std and
    per-seed values over the seeds evaluated on every column (`seeds` of the entry); methods without such a
    seed are left out."""
    summary = {}
    for method in methods:
        table = {(r["seed"], r[axis]): r["pc_success"] for r in rows if r["method"] == method}
        done = [s for s in seeds if all((s, v) in table for v in variations)]
        if not done:
            continue
        entry = {column_key(axis, v): _stats([table[(s, v)] for s in done]) for v in variations}
        entry["average"] = _stats([float(np.mean([table[(s, v)] for v in variations])) for s in done])
        summary[method] = {**entry, "seeds": done}
    return summary


def write_results(cfg: BenchmarkConfig, this_run: list[dict]) -> dict:
    """Write `results.json`, `table.md` and `success.png` into `cfg.out`; return the results."""
    rows, missing = collect_evaluations(cfg)
    by_robot = {
        robot: summarise(
            [r for r in rows if r["robot"] == robot], cfg.policies, cfg.seed_list(), cfg.columns, cfg.axis
        )
        for robot in cfg.eval_robots
    }
    summary = by_robot[cfg.train_robot]
    if not summary:
        where = cfg.out / ("*" if cfg.metaworld else "") / "eval"
        raise FileNotFoundError(
            f"No eval_info.json under {where} completes a seed of {cfg.policies} on {cfg.axis}s "
            f"{cfg.columns}: nothing to report."
        )
    log = cfg.out / COMMAND_LOG
    speed = cfg.out / "speed.json"
    trained = {METHODS[n].trained_as or n for n in cfg.policies}
    if cfg.metaworld:
        axis = {"env_type": METAWORLD, "tasks": cfg.tasks, "train_robot": cfg.train_robot}
        datasets = {"datasets": {t: os.path.relpath(cfg.dataset_of(t), cfg.out) for t in cfg.tasks}}
        sensing = {}
    else:  # the door's settings as before MetaWorld
        axis = {"variations": cfg.variations}
        datasets = {"dataset": os.path.relpath(cfg.dataset, cfg.out)}
        sensing = {"sensing": {"cloud_source": cfg.env.cloud_source, "depth_noise": cfg.env.depth_noise}}
    curves = cfg.out.glob("*/curves/*.png" if cfg.metaworld else "curves/*.png")
    results = {
        "created": dt.datetime.now().isoformat(timespec="seconds"),
        "machine": machine(),
        "preset": cfg.preset,
        "settings": {
            **{k: v for k, v in vars(cfg.settings).items() if k != "seeds"},
            "configs": cfg.configs or cfg.settings.configs,
            "seeds": cfg.seed_list(),
            **axis,
            "eval_robots": cfg.eval_robots,
            "device": cfg.device_name(),
            "amp": cfg.amp,
            **datasets,
            # The env knobs every command got (`--env.<knob>`), and the door's sensing, set or not.
            "env": cfg.env_knobs,
            **sensing,
        },
        "methods": {
            n: {"label": METHODS[n].label, "trained_as": METHODS[n].trained_as} for n in cfg.policies
        },
        "budgets": {n: training_budget(cfg, METHODS[n]) for n in sorted(trained)},
        "notes": [SCRATCH_NOTE] if "act" in cfg.policies else [],
        "evaluations": rows,
        "missing": missing,
        "summary": summary,  # on the training arm, as before `eval_robots`
        "summary_by_robot": by_robot,
        "speed": json.loads(speed.read_text()) if speed.exists() else None,
        "curves": sorted(str(p) for p in curves),
        "paper": None if cfg.metaworld else {"table_4_1": PAPER, "inference_fps": PAPER_FPS},
        "commands": [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else [],
        "this_run": this_run,
    }
    # Records of an older run, or of this folder before it moved, name where it was then.
    results = relative_paths(results, cfg.out, also=tuple(recorded_results_folders(results)))
    (cfg.out / "results.json").write_text(json.dumps(results, indent=2))
    (cfg.out / "table.md").write_text(markdown(results))
    plot(results, cfg.out / "success.png")
    return results


def sensing(settings: dict) -> dict:
    """The door sensing of a results folder's `settings`; a door folder written before the env knobs used the
    mask; MetaWorld has no such knobs."""
    if "tasks" in settings:
        return {}
    return settings.get("sensing", {"cloud_source": "mask", "depth_noise": "none"})


def sensing_label(settings: dict) -> str:
    """`cloud_source=crop, depth_noise=realsense_d435` and any other env knob the run set."""
    knobs = {**settings.get("env", {}), **sensing(settings)}
    return ", ".join(f"{key}={value}" for key, value in knobs.items()) or "the env's defaults"


def _cell(stats: dict) -> str:
    return f"{stats['mean']:.1f} ± {stats['std']:.1f}"


def success_table(results: dict, robot: str | None = None) -> str:
    """Table 4-1 on arm `robot` (default the training arm): rows = methods, columns = success % per variation
    (MetaWorld: per task) and the average, mean ± std over seeds."""
    axis, values = columns(results["settings"])
    header = ["Method", *[_column_label(axis, v) for v in values], "average (%)", "seeds"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, entry in results["summary_by_robot"][robot or train_robot(results)].items():
        cells = [_cell(entry[column_key(axis, v)]) for v in values] + [_cell(entry["average"])]
        seeds = ", ".join(map(str, entry["seeds"]))
        # MetaWorld's table (new) also says how many: "0, 1, 2 (3 seeds)".
        count = len(entry["seeds"])
        cells.append(f"{seeds} ({count} seed{'s' if count > 1 else ''})" if axis == "task" else seeds)
        lines.append(f"| {results['methods'][name]['label']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def arm_title(robot: str) -> str:
    return (
        f"Evaluated on the {ARM_NAMES.get(robot, robot)} (trained on {ARM_NAMES[TRAIN_ROBOT]} demonstrations)"
    )


def transfer_sections(results: dict) -> list[str]:
    """Title, note and table of every other arm with a finished seed (cross-embodiment transfer)."""
    parts = []
    for robot, summary in results["summary_by_robot"].items():
        if robot != train_robot(results) and summary:
            parts += [
                f"## {arm_title(robot)}",
                f"The same checkpoints, seeds and episodes with `--env.robot={robot}`, no retraining.",
                success_table(results, robot),
            ]
    return parts


def speed_table(speed: dict) -> str:
    header = "| Policy | ms per chunk | ms per queued step | actions per chunk | control steps/s |"
    lines = [header, "|---|---|---|---|---|"]
    for name, s in speed["policies"].items():
        lines.append(
            f"| {name} | {s['chunk_ms']:.1f} | {s['step_ms']:.1f} | {s['n_action_steps']} | "
            f"{s['control_steps_per_s']:.1f} |"
        )
    return "\n".join(lines)


def missing_summary(results: dict) -> list[str]:
    """The evaluations `results` lacks, grouped for reading: "act seeds 1, 2" for seeds with none done, else
    "dp3 seed 0: ur5e variations 3, 4" (`results["missing"]` lists every one)."""
    settings = results["settings"]
    axis, values = columns(settings)
    done = {(r["method"], r["seed"], r["robot"], r[axis]) for r in results["evaluations"]}
    parts = []
    for method in results["methods"]:
        empty = []
        for seed in settings["seeds"]:
            todo = {
                robot: [v for v in values if (method, seed, robot, v) not in done]
                for robot in settings["eval_robots"]
            }
            if all(len(v) == len(values) for v in todo.values()):
                empty.append(seed)
                continue
            todo = {robot: v for robot, v in todo.items() if v}
            if todo and axis == "task":  # one arm: "act seed 0: door-open-v3, window-open-v3"
                parts.append(f"{method} seed {seed}: " + ", ".join(v for t in todo.values() for v in t))
            elif todo:
                parts.append(
                    f"{method} seed {seed}: "
                    + ", ".join(f"{robot} {_plural('variation', v)}" for robot, v in todo.items())
                )
        if empty:
            parts.append(f"{method} {_plural('seed', empty)}")
    return parts


def _plural(noun: str, items: list) -> str:
    return f"{noun}{'s' if len(items) > 1 else ''} {', '.join(map(str, items))}"


def busy_hours(commands: list[dict]) -> float | None:
    """Wall time [h] during which at least one job ran: the union of the jobs' intervals, from the command
    log records that carry a `finished` time (None without any). Idle gaps between invocations do not
    count, so job time / busy time is how many jobs ran side by side on average."""
    intervals = sorted(
        (end - c["duration_s"], end)
        for c in commands
        if c.get("status") == "ran" and "finished" in c
        for end in [dt.datetime.fromisoformat(c["finished"]).timestamp()]
    )
    if not intervals:
        return None
    busy, (start, end) = 0.0, intervals[0]
    for next_start, next_end in intervals[1:]:
        if next_start > end:
            busy, start = busy + end - start, next_start
        end = max(end, next_end)
    return (busy + end - start) / 3600


def job_time_table(results: dict) -> str:
    """Hours the jobs that ran took, by kind and method, summed from the command log (also those of earlier
    invocations that this run reused; a job run again counts once, with its last run, whose result is in
    the folder): where a benchmark's time goes. Jobs run side by side (`--local_jobs`, Slurm, separate
    invocations), so the sum can exceed the wall time, which follows the table."""
    # Reused, failed, or a log older than the status field: no time to count.
    latest = {c["job"]: c for c in results["commands"] if c.get("status") == "ran"}
    totals: dict[tuple[str, str], list[float]] = {}
    for command in latest.values():
        words = command["job"].split()
        method = words[1] if len(words) > 1 and words[1] in METHODS else ""
        totals.setdefault((command["kind"], method), []).append(command["duration_s"])
    lines = ["| job | method | jobs | hours |", "|---|---|---|---|"]
    for (kind, method), durations in sorted(totals.items()):
        lines.append(f"| {kind} | {method or '-'} | {len(durations)} | {sum(durations) / 3600:.2f} |")
    total = sum(sum(d) for d in totals.values()) / 3600
    lines.append(f"| all | | {sum(len(d) for d in totals.values())} | {total:.2f} |")
    timed = [c for c in latest.values() if "finished" in c]
    if timed:
        hours = sum(c["duration_s"] for c in timed) / 3600
        busy = busy_hours(timed)
        lines.append(
            f"\nWall time while jobs ran: {busy:.2f} h for {hours:.2f} h of job time ({hours / busy:.2f} jobs "
            f"side by side on average; the {len(timed)} jobs whose log records when they finished)."
        )
    return "\n".join(lines)


def _metaworld_intro(results: dict) -> list[str]:
    """Title and protocol of a MetaWorld results folder's `table.md`."""
    settings = results["settings"]
    knobs = settings.get("env", {})
    placement = (
        "the placement the env knobs below set"
        if "object_xy" in knobs or "object_yaw_deg" in knobs
        else "MetaWorld's own randomisation of the object's position (the standard protocol)"
    )
    demos = (
        "at the placement the env knobs below set"
        if "object_xy" in knobs
        else "at one placement (the centre of MetaWorld's range, ±2 cm, ±3 deg) from varied hand starts"
    )
    return [
        f"# MetaWorld ({', '.join(settings['tasks'])}), preset `{results['preset']}`",
        f"Success rate [%] over {settings['eval_episodes']} episodes per task and seed, {placement}; mean ± std "
        f"over the training seeds of the last column (of {settings['seeds']}). Each task's methods are trained "
        f"on its own {settings['num_demos']} demonstrations (MetaWorld's scripted policy), {demos}.",
    ]


def markdown(results: dict) -> str:
    """`table.md`: success table, the paper's numbers, training budgets, inference speed, settings."""
    settings, m = results["settings"], results["machine"]
    seeds = settings["seeds"]
    metaworld = "tasks" in settings
    intro = (
        _metaworld_intro(results)
        if metaworld
        else [
            f"# Spatial generalisation (paper Table 4-1), preset `{results['preset']}`",
            f"Success rate [%] over {settings['eval_episodes']} episodes per variation and seed; mean ± std over "
            f"the training seeds of the last column (of {seeds}). Trained on {settings['num_demos']} "
            "demonstrations of variation 1.",
        ]
    )
    parts = [
        f"{intro[0]}",
        f"{intro[1]} Machine: {m['cpu']} ({m['cpu_count']} cores), GPU {m['gpu']}, device "
        f"`{settings['device']}`{' (mixed precision)' if settings.get('amp') else ''}, torch {m['torch']}, "
        f"LeRobot {m['lerobot']}; {results['created']}.",
        f"Env (every recording and evaluation): `{sensing_label(settings)}`.",
        success_table(results),
        *[f"Note: {note}" for note in results["notes"]],
        *([f"Not evaluated yet: {'; '.join(missing_summary(results))}."] if results["missing"] else []),
        *(
            []
            if metaworld
            else [
                "Paper (Table 4-1; average %, ours per variation from section 4.2): ACT 30.0, DP3 15.0, "
                "ours 100 / 100 / 100 / 80, average 95.0."
            ]
        ),
        *transfer_sections(results),
        "## Training budgets",
        "| Training | steps | batch size | samples |\n|---|---|---|---|\n"
        + "\n".join(
            f"| {n} | {b['steps']} | {b['batch_size']} | {b['steps'] * b['batch_size']} |"
            for n, b in results["budgets"].items()
        ),
    ]
    if results["commands"]:
        parts += ["## Job time (`commands.jsonl`)", job_time_table(results)]
    if results["speed"]:
        parts += [
            "## Inference speed (whole pipeline: env obs -> processors -> policy -> base-frame action)",
            speed_table(results["speed"]),
            f"Device `{results['speed']['device']}`"
            + ("" if metaworld else f"; paper: {PAPER_FPS} FPS")
            + ("." if not metaworld else f", on {settings['tasks'][0]}."),
        ]
    return "\n\n".join(parts) + "\n"


# Settings two results folders must share for their success rates to be compared as a sensing change.
_COMPARED_SETTINGS = ("num_demos", "eval_episodes", "episode_length", "eval_episode_length", "configs",
                      "variations", "device", "amp")  # fmt: skip


def _seeds(seeds: list[int]) -> str:
    return ", ".join(str(seed) for seed in seeds)


def _shared_seed_change(base: dict, other: dict) -> str:
    """The change of a method's average success over the seeds both summaries have, e.g. "-6.2 (0)"."""
    shared = [seed for seed in base["seeds"] if seed in other["seeds"]]
    if not shared:
        return "-"
    means = [
        float(np.mean([entry["average"]["per_seed"][entry["seeds"].index(seed)] for seed in shared]))
        for entry in (base, other)
    ]
    return f"{means[1] - means[0]:+.1f} ({_seeds(shared)})"


def compare_table(base: dict, other: dict, robot: str = TRAIN_ROBOT) -> str:
    """What each method loses from the results `base` to `other` (e.g. `mask` to `crop` + noise): its average
    success [%] in each (mean ± std over its seeds, the seeds in brackets), the difference of the means in
    points, and the difference over only the seeds both have (two runs often have different seeds).

    A method in only one of them gets "-" in the other; the settings the two runs do not share (other than
    the env) are listed under the table, as they make the difference more than the sensing's.
    """
    labels = [sensing_label(r["settings"]) for r in (base, other)]
    summaries = [r["summary_by_robot"].get(robot, {}) for r in (base, other)]
    header = [
        "Method", f"average (%), {labels[0]}", f"average (%), {labels[1]}", "change (points)",
        "change on the seeds in both (points)",
    ]  # fmt: skip
    lines = [
        f"## What each method loses from `{labels[0]}` to `{labels[1]}` ({ARM_NAMES.get(robot, robot)})",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    methods = {**base["methods"], **other["methods"]}
    for name in [m for m in methods if any(m in s for s in summaries)]:
        entries = [s.get(name) for s in summaries]
        cells = [f"{_cell(e['average'])} ({_seeds(e['seeds'])})" if e else "-" for e in entries]
        both = all(entries)
        difference = f"{entries[1]['average']['mean'] - entries[0]['average']['mean']:+.1f}" if both else "-"
        lines.append(
            f"| {methods[name]['label']} | {cells[0]} | {cells[1]} | {difference} | "
            + (_shared_seed_change(*entries) if both else "-")
            + " |"
        )
    differing = [
        f"{key}: {base['settings'].get(key)} vs {other['settings'].get(key)}"
        for key in _COMPARED_SETTINGS
        if base["settings"].get(key) != other["settings"].get(key)
    ]
    if differing:
        lines.append(f"\nThe two runs also differ in: {'; '.join(differing)}.")
    return "\n".join(lines)


def plot(results: dict, path: Path) -> None:
    """Figure 4-3: grouped bars of success % per variation (and average), one bar per method, std error bars;
    one panel per evaluated arm with a finished seed, each method in the same colour on every panel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axis, values = columns(results["settings"])
    groups = [column_key(axis, v) for v in values] + ["average"]
    colours = {name: f"C{i}" for i, name in enumerate(results["methods"])}
    panels = {robot: summary for robot, summary in results["summary_by_robot"].items() if summary}
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(1.6 * len(groups) + 2, 3.6 * len(panels)), squeeze=False
    )
    for ax, (robot, summary) in zip(axes[:, 0], panels.items(), strict=True):
        width = 0.8 / len(summary)
        for i, (name, entry) in enumerate(summary.items()):
            x = np.arange(len(groups)) + (i - (len(summary) - 1) / 2) * width
            means = [entry[g]["mean"] for g in groups]
            stds = [entry[g]["std"] for g in groups]
            label = results["methods"][name]["label"]
            ax.bar(x, means, width, yerr=stds, capsize=3, color=colours[name], label=label)
        ticks = [_column_label(axis, v) for v in values] + ["average"]
        ax.set_xticks(np.arange(len(groups)), ticks, fontsize=8 if axis == "task" else None)
        world = "MetaWorld" if axis == "task" else "Door opening"
        ax.set_title(
            f"{world}, preset {results['preset']} ({len(results['settings']['seeds'])} seed(s))"
            if robot == train_robot(results)
            else arm_title(robot)
        )
        # Room above 100 % for the legend, which otherwise hides the bars of the last group.
        ax.set_ylim(0, 128)
        ax.set_yticks(range(0, 101, 20))
        ax.set_ylabel("success rate [%]")
        ax.legend(fontsize=7, loc="upper center", ncol=3, frameon=False)
    m, settings = results["machine"], results["settings"]
    where = (
        f"{settings['num_demos']} demos per task, {settings['eval_episodes']} episodes per task"
        if axis == "task"
        else f"{settings['num_demos']} demos of variation 1, {settings['eval_episodes']} episodes per variation"
    )
    caption = f"{where} and seed; {m['cpu']} ({m['cpu_count']} cores), GPU {m['gpu']}, {results['created']}"
    fig.text(0.01, 0.01, caption, fontsize=6, color="0.4")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=150)
    plt.close(fig)


def _relocated(value, folder: Path, recorded: list[str]):
    """`value` with the paths written from the results folder it `recorded` (its spellings, found in the
    file) made relative to that folder; an absolute one is the base of the paths outside it."""
    absolute = [r for r in recorded if os.path.isabs(r)]
    return relative_paths(value, Path(absolute[0]) if absolute else folder, also=tuple(recorded))


def relocate(folder: Path) -> list[Path]:
    """Rewrite the files of a results folder made elsewhere (another machine, checkout or folder, or an
    older version of this code) with its paths relative to it; return the files changed.

    `results.json` and `speed.json` are rewritten from their own contents, every number as it was; a curves
    file's footer names its training relative to the results folder it ran in, and its figure is drawn again
    from the numbers beside it (`curves/<name>.json`). `table.md` and `success.png` name no path and stay.
    """
    from lerobot_objectcentric.visualize.curves import plot_curves

    changed = []
    documents = {name: folder / name for name in ("results.json", "speed.json") if (folder / name).is_file()}
    loaded = {name: json.loads(path.read_text()) for name, path in documents.items()}
    recorded = recorded_results_folders(list(loaded.values()))
    for name, path in documents.items():
        new = _relocated(loaded[name], folder, recorded)
        if new != loaded[name]:
            path.write_text(json.dumps(new, indent=2))
            changed.append(path)
    for path in sorted((folder / "curves").glob("*.json")):
        numbers = json.loads(path.read_text())
        footer = _relocated(numbers["footer"], folder, recorded_results_folders(numbers["footer"]))
        if footer == numbers["footer"]:
            continue
        path.write_text(json.dumps({**numbers, "footer": footer}, indent=2))
        validation = {int(step): terms for step, terms in numbers["validation"].items()}
        plot_curves(numbers["train"], validation, path.with_suffix(".png"), footer)
        changed += [path, path.with_suffix(".png")]
    return changed


def main(argv: list[str] | None = None) -> None:
    """`python -m lerobot_objectcentric.benchmark.report --relocate FOLDER [FOLDER ...]`, or
    `... --compare BASE OTHER [--output FILE]`: the table of `compare_table`, printed and written to FILE."""
    import argparse

    parser = argparse.ArgumentParser(description="Rewrite or compare benchmark results folders.")
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument(
        "--relocate",
        nargs="+",
        type=Path,
        metavar="FOLDER",
        help=" ".join(relocate.__doc__.split("\n\n")[0].split()),
    )
    action.add_argument(
        "--compare", nargs=2, type=Path, metavar=("BASE", "OTHER"),
        help="What each method loses from BASE's results to OTHER's (e.g. mask to crop + noise).",
    )  # fmt: skip
    parser.add_argument("--output", type=Path, help="With --compare: also write the table (Markdown) here.")
    args = parser.parse_args(argv)
    if args.compare:
        results = [json.loads((folder / "results.json").read_text()) for folder in args.compare]
        robots = [r for r in results[0]["summary_by_robot"] if r in results[1]["summary_by_robot"]]
        table = "\n\n".join(compare_table(*results, robot) for robot in robots) + "\n"
        print(table, end="")
        if args.output:
            args.output.write_text(table)
        return
    for folder in args.relocate:
        for path in relocate(folder):
            print(f"rewrote {path}")


if __name__ == "__main__":
    main()
