"""How env worker processes start: forked from this process where that is safe, else from a new interpreter.

A new worker (`spawn`, or the `forkserver` that LeRobot's AsyncVectorEnv uses) first imports the script
that launched it, which for any LeRobot CLI is all of LeRobot: about 9 s of one core on a 2-core AMD EPYC
before its first env exists. A forked worker inherits those imports and builds its env in about a second.
"""

import sys


def fork_is_safe() -> bool:
    """Whether this process may fork workers that render: on Linux, and only before it made a GL context or
    a CUDA context, neither of which survives a fork (EGL's state and the software rasteriser's threads,
    the CUDA driver's)."""
    from gym_door.rendering import made_gl_context

    if not sys.platform.startswith("linux") or made_gl_context():
        return False
    torch = sys.modules.get("torch")
    return torch is None or not torch.cuda.is_initialized()
