"""Where the benchmark's files are, and paths written relative to a results folder.

A results folder is committed and read on other machines, so the files the benchmark writes into it
(`results.json`, `table.md`, `speed.json`, `commands.jsonl`, `curves/*.json` and their figures) name paths
relative to it, console scripts by their name and the shipped training presets as `configs/<name>.json`:
nothing in them names the machine, the checkout or the folder that made them, and a moved folder reports the
same.
"""

import os
import re
import sys
from pathlib import Path

from lerobot_objectcentric.metaworld.tasks import TASKS as METAWORLD_TASKS


def _config_dir() -> Path:
    """The training presets: installed beside the package by a wheel, the top-level `configs/` in a clone."""
    package = Path(__file__).resolve().parents[1]
    installed = package / "configs"
    return installed if installed.is_dir() else package.parent / "configs"


CONFIG_DIR = _config_dir()

# An absolute path inside a string: at its start or after a space, `=`, a quote, a bracket or a comma, up to
# the next space, quote, comma or bracket ("//" is a URL's, not a path).
ABSOLUTE_PATH = re.compile(r"(?<![^\s=\"'(\[,])/(?!/)[^\s\"',;|()\[\]]+")
_TOKEN_END = r"(?=$|[\s\"',;|()\[\]])"
# A console script or Python of any environment (`/x/.venv/bin/lerobot-eval` -> `lerobot-eval`).
_SCRIPT = re.compile(r"(?<![^\s=])/\S*?/bin/(lerobot-[\w-]+|python[\d.]*|accelerate)(?=$|\s)")
# A shipped config of any checkout of this package (a results folder extended by a newer one).
_SHIPPED_CONFIG = re.compile(r"(?<![^=\s])/\S*?/configs/([\w.-]+\.json)")
# The benchmark's own sub-folders (`train/<method>/seed<S>`, `eval/<method>/seed<S>`, `logs/<job>.log`, those of a
# MetaWorld task under `<task>/`): the part of a path before them is the results folder of the run that wrote it.
# A path that starts at a task folder (`drawer-open-v3/train/...`) is already relative to it.
_TASK_FOLDER = "|".join(re.escape(task) for task in METAWORLD_TASKS)
_NOT_A_TASK_FOLDER = "".join(f"(?<!{re.escape(task)})" for task in METAWORLD_TASKS)
_RESULTS_SUBFOLDER = re.compile(
    rf"(?<![^\s=(\[,])([^\s=\"',;|()\[\]]+?){_NOT_A_TASK_FOLDER}/(?:(?:{_TASK_FOLDER})/)?"
    r"(?:(?:train|eval)/[\w.-]+/seed\d+|logs/[\w.-]+\.log)"
)


def relative_paths(value, out: Path, also: tuple[str, ...] = ()):
    """`value` (JSON-like) with every path written relative to the results folder `out`.

    Args:
        value: A string, or lists and dicts of them (other values pass through).
        out: The results folder the paths in `value` were written from (absolute, or relative to the working
            folder of the run that wrote them).
        also: Other spellings of that folder in `value` (e.g. both `/tmp/x/outputs/demo` and `outputs/demo`).

    Console scripts become their name, a shipped config `configs/<name>.json`, and any other absolute path
    the path from `out` to it (`../data/door_v1`).
    """
    if isinstance(value, dict):
        return {k: relative_paths(v, out, also) for k, v in value.items()}
    if isinstance(value, list):
        return [relative_paths(v, out, also) for v in value]
    if not isinstance(value, str):
        return value
    base = os.path.abspath(out)
    prefixes = sorted({str(Path(base).resolve()), base, str(out), *also} - {".", ""}, key=len, reverse=True)
    for prefix in prefixes:
        value = re.sub(re.escape(prefix) + "/", "", value)
        value = re.sub(re.escape(prefix) + _TOKEN_END, ".", value)
    script_dir = str(Path(sys.executable).parent) + os.sep
    value = value.replace(script_dir, "").replace(str(CONFIG_DIR) + os.sep, "configs/")
    value = _SCRIPT.sub(lambda m: m[1], value)
    value = _SHIPPED_CONFIG.sub(lambda m: f"configs/{m[1]}" if (CONFIG_DIR / m[1]).is_file() else m[0], value)
    return ABSOLUTE_PATH.sub(lambda m: os.path.relpath(m[0], base), value)


def _strings(value) -> list[str]:
    if isinstance(value, dict):
        return [s for v in value.values() for s in _strings(v)]
    if isinstance(value, list):
        return [s for v in value for s in _strings(v)]
    return [value] if isinstance(value, str) else []


def recorded_results_folders(value) -> list[str]:
    """The spellings of the results folder that the paths in `value` name, longest first: the part before
    its `train/<method>/seed<S>`, `eval/...` or `logs/<job>.log` (none for paths already relative to it)."""
    found = {m[1] for text in _strings(value) for m in _RESULTS_SUBFOLDER.finditer(text)}
    return sorted(found, key=len, reverse=True)
