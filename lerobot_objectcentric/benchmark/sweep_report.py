"""The figures and numbers of `lerobot-door-sweep`: `sweep.json`, a placement map per method (MetaWorld: per method
and task), the curves."""

import itertools
import json
import os
import platform
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from lerobot_objectcentric.benchmark.config import METHODS, TRAIN_ROBOT
from lerobot_objectcentric.benchmark.jobs import EVAL_INFO
from lerobot_objectcentric.benchmark.report import ARM_NAMES
from lerobot_objectcentric.benchmark.sweep_config import GRIDS, METAWORLD_GRIDS, SweepConfig, cells, rejection


def collect(cfg: SweepConfig) -> dict:
    """Every finished cell's success [%] (`overall.pc_success` of its `eval_info.json`), per method and axis.

    Returns:
        {"settings": ..., "methods": {method: {axis: [{**coords, "cell", "pc_success"}, ...]}},
        "missing": [cell folders without a result]}. A cell the env rejects has `pc_success` None and the
        env's reason as `rejected`. On MetaWorld each row also names its `task`, and `settings` holds each
        task's swept values (`task_values`).
    """
    methods, missing = {}, []
    for name in cfg.policies:
        per_axis = {}
        for task in cfg.task_list:
            for axis, axis_cells in cells(cfg, task).items():
                rows = per_axis.setdefault(axis, [])
                of = {"task": task} if task else {}
                for cell in axis_cells:
                    reason = rejection(cfg, cell, task)
                    if reason is not None:
                        rows.append(
                            {"cell": cell.name, **of, **cell.coords, "pc_success": None, "rejected": reason}
                        )
                        continue
                    info = cfg.cell_dir(name, axis, cell, task) / EVAL_INFO
                    if not info.exists():
                        missing.append(str(info.parent.relative_to(cfg.out)))
                        continue
                    success = json.loads(info.read_text())["overall"]["pc_success"]
                    rows.append({"cell": cell.name, **of, **cell.coords, "pc_success": float(success)})
        methods[name] = per_axis
    grid = (METAWORLD_GRIDS if cfg.metaworld else GRIDS)[cfg.grid]
    per_task = (
        {"tasks": cfg.tasks, "task_values": {task: grid.axis_values(task) for task in cfg.tasks}}
        if cfg.metaworld
        else {}
    )
    settings = {
        "grid": cfg.grid,
        "grid_values": grid.__dict__ | {"episodes": cfg.n_episodes},
        **per_task,
        "seed": cfg.seed,
        "robot": cfg.robot,
        # The base env's knobs other than the door env's defaults (`SweepConfig.env`).
        "env": cfg.base_knobs,
        # Relative to the sweep folder, so the file does not name the machine that ran it.
        "benchmark_dir": os.path.relpath(Path(cfg.benchmark_dir).resolve(), cfg.out.resolve()),
        "machine": f"{platform.machine()}, {platform.processor() or 'cpu'}",
    }
    return {"settings": settings, "methods": methods, "missing": missing}


def placement_map(results: dict, method: str, path: Path, task: str | None = None) -> None:
    """Heat map of success over (x, y), one panel per door (MetaWorld: `task`'s object) yaw, numbers in the
    cells; on MetaWorld a cell inside MetaWorld's own placement range is marked `*`."""
    rows = [r for r in results["methods"][method].get("placement", []) if r.get("task") == task]
    grid = results["settings"]["task_values"][task] if task else results["settings"]["grid_values"]
    xs, ys, yaws = list(grid["x"]), list(grid["y"]), list(grid["yaw"])
    what = "object" if task else "door"
    fig, axes = plt.subplots(1, len(yaws), figsize=(3.2 * len(yaws), 3.2), squeeze=False, sharey=True)
    for ax, yaw in zip(axes[0], yaws, strict=True):
        image, rejected, inside = np.full((len(xs), len(ys)), np.nan), set(), set()
        for row in rows:
            if row["yaw_deg"] == yaw:
                cell = xs.index(row["x"]), ys.index(row["y"])
                if row.get("in_metaworld_range"):
                    inside.add(cell)
                if row["pc_success"] is None:
                    rejected.add(cell)
                else:
                    image[cell] = row["pc_success"]
        ax.imshow(image, vmin=0, vmax=100, cmap="RdYlGn", origin="lower", aspect="auto")
        for (i, j), value in np.ndenumerate(image):
            # "x": the env rejects the placement (the door through the arm); "-": not evaluated yet.
            text = "x" if (i, j) in rejected else "-" if np.isnan(value) else f"{value:.0f}"
            ax.text(j, i, text + ("*" if (i, j) in inside else ""), ha="center", va="center", fontsize=8)
        if task:  # MetaWorld's cells lie at fractions of each task's range: 0.875, 0.075
            ax.set_xticks(range(len(ys)), [f"{y:+.3f}".rstrip("0").rstrip(".") for y in ys], fontsize=7)
            ax.set_yticks(range(len(xs)), [f"{x:+.3f}".rstrip("0").rstrip(".") for x in xs], fontsize=7)
        else:
            ax.set_xticks(range(len(ys)), [f"{y:+.2f}" for y in ys], fontsize=7)
            ax.set_yticks(range(len(xs)), [f"{x:.2f}" for x in xs], fontsize=7)
        ax.set_xlabel(f"{what} y [m]")
        ax.set_title(f"yaw {yaw:+.0f} deg", fontsize=9)
    axes[0][0].set_ylabel(f"{what} x [m]")
    label = METHODS[method].label if method in METHODS else method
    robot = results["settings"]["robot"]
    arm = "" if robot == TRAIN_ROBOT or task else f" on the {ARM_NAMES.get(robot, robot)}"
    episodes = results["settings"]["grid_values"]["episodes"]
    title = (
        f"{label}, {task}: success [%] per object placement ({episodes} episodes per cell; "
        "*: position inside MetaWorld's own range)"
        if task
        else f"{label}{arm}: success [%] per door placement ({episodes} episodes per cell; x: door through the arm)"
    )
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def curves(results: dict, axis: str, key: str, xlabel: str, path: Path) -> None:
    """Success over one axis (door scale, camera angle), one line per method."""
    fig, ax = plt.subplots(figsize=(4.8, 3.2))
    for method, per_axis in results["methods"].items():
        rows = sorted(
            (r for r in per_axis.get(axis, []) if r["pc_success"] is not None), key=lambda r: r[key]
        )
        if rows:
            label = METHODS[method].label if method in METHODS else method
            ax.plot([r[key] for r in rows], [r["pc_success"] for r in rows], "o-", label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success [%]")
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write(cfg: SweepConfig) -> dict:
    """Write `sweep.json` and the figures of the finished cells into the sweep folder."""
    results = collect(cfg)
    (cfg.out / "sweep.json").write_text(json.dumps(results, indent=2))
    for method, task in itertools.product(cfg.policies, cfg.task_list):
        if any(r.get("task") == task for r in results["methods"][method].get("placement", [])):
            name = f"placement_map_{method}_{task}.png" if task else f"placement_map_{method}.png"
            placement_map(results, method, cfg.out / name, task)
    if "door_scale" in cfg.axes:
        curves(results, "door_scale", "door_scale", "door scale (at placement 1)", cfg.out / "door_scale.png")
    if "camera_arc" in cfg.axes:
        curves(
            results,
            "camera_arc",
            "angle_deg",
            "camera turned about the door [deg]",
            cfg.out / "camera_arc.png",
        )
    if results["missing"]:
        print(f"{len(results['missing'])} cells have no result yet (e.g. {results['missing'][0]}).")
    return results
