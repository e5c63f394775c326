"""Where `lerobot-eval`'s time goes: the real command, with wall-clock totals of its rollout's parts.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 python benchmarks/bench_eval_split.py --policy.path=... --env.type=door \
        --env.variation=2 --env.obs_type=clouds --eval.n_episodes=20 --eval.batch_size=2 --seed=100000

Takes `lerobot-eval`'s arguments and runs its `main()` in this process, timing, in the main process: the
vector env's `step` (all envs in parallel, up to the slowest), its `call` (LeRobot renders the video frames
through it), `reset`, the policy's `select_action`, and every processor pipeline. Printed at exit, after
LeRobot's own summary; the gaps to the wall time are start-up (imports, envs, policy) and writing videos.
"""

import atexit
import sys
import time
from collections import Counter, defaultdict

import gymnasium as gym
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.processor.pipeline import DataProcessorPipeline
from lerobot.scripts.lerobot_eval import main

from lerobot_objectcentric.policies.dp3.modeling_dp3 import DP3Policy
from lerobot_objectcentric.policies.objectcentric_act.modeling_objectcentric_act import ObjectCentricACTPolicy

TOTALS: defaultdict[str, float] = defaultdict(float)
CALLS: Counter[str] = Counter()


def timed(cls: type, name: str, key: str) -> None:
    """Replace `cls.name` by a wrapper adding its wall time to `TOTALS[key]`."""
    method = getattr(cls, name)

    def wrapper(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return method(self, *args, **kwargs)
        finally:
            TOTALS[key] += time.perf_counter() - start
            CALLS[key] += 1

    setattr(cls, name, wrapper)


@atexit.register
def report() -> None:
    print("\n| part | total [s] | calls | per call [ms] |\n|---|---|---|---|")
    for key in sorted(TOTALS, key=TOTALS.get, reverse=True):
        print(f"| {key} | {TOTALS[key]:.2f} | {CALLS[key]} | {1000 * TOTALS[key] / CALLS[key]:.2f} |")


if __name__ == "__main__":
    for vector_env in (gym.vector.AsyncVectorEnv, gym.vector.SyncVectorEnv):
        for method in ("step", "call", "reset"):
            timed(vector_env, method, f"env.{method}")
    timed(DataProcessorPipeline, "__call__", "processors")
    for policy in (ObjectCentricACTPolicy, DP3Policy, ACTPolicy):
        timed(policy, "select_action", "policy.select_action")
    sys.argv[0] = "lerobot-eval"
    main()
