"""The memory figure of ``antmarch bench``: the peak resident memory of a fresh process that runs
one env and nothing else (:func:`rss_in_fresh_process`); :data:`PROBE_PRELUDE` is what every
memory probe, the batched API's too, starts with."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["PROBE_PRELUDE", "rss_in_fresh_process", "run_probe"]

# Run by rss_in_fresh_process: one env, nothing else, then its frames. The peak is VmHWM, the
# high-water mark of this process's own memory: ru_maxrss would also count the parent's, as
# Linux carries it over fork and exec. (Without /proc, ru_maxrss in KiB is the fallback.)
#: What every memory probe starts with: its peak (VmHWM) and the other status lines, in MB.
PROBE_PRELUDE = """
import importlib, json, resource, sys
import numpy as np

def status(key):
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None

def peak():
    hwm = status("VmHWM")
    return hwm if hwm is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
"""
_RSS_PROBE = (
    PROBE_PRELUDE
    + """
args = json.loads(sys.argv[1])
module = importlib.import_module(args["module"])
out = {"imports_mb": peak()}
env = module.parallel_env(render_mode="rgb_array", **args["kwargs"])
env.reset(seed=args["seed"])
rng = np.random.default_rng(args["seed"])
for _ in range(args["steps"]):
    if not env.agents:
        break
    env.step(dict(zip(env.agents, rng.uniform(-1, 1, (len(env.agents), 2)).astype(np.float32))))
out.update(env_mb=peak(), private_mb=status("RssAnon"), shared_libs_mb=status("RssFile"))
for view in args["views"]:
    for _ in range(3):
        env.unwrapped.frame(view)
out["with_render_mb"] = peak()
print(json.dumps(out))
"""
)


def rss_in_fresh_process(
    module: str, kwargs: Mapping[str, Any], steps: int, seed: int, views: Sequence[str]
) -> dict:
    """Peak resident memory (MB) of a new Python process that runs only ``module``'s env.

    The process builds ``module.parallel_env(**kwargs)``, resets it and steps it ``steps``
    times with random actions (``env_mb``), then draws frames of ``views``
    (``with_render_mb``); see the module docstring for the other figures.
    """
    args = {"module": module, "kwargs": dict(kwargs), "steps": steps, "seed": seed, "views": list(views)}
    return run_probe(_RSS_PROBE, args, module)


def run_probe(script: str, args: Mapping[str, Any], what: str) -> dict:
    """Run probe ``script`` (which starts with :data:`PROBE_PRELUDE`) in a new Python process
    with ``args`` as JSON in its ``sys.argv[1]``; the JSON object it prints last. A probe that
    fails is a RuntimeError naming ``what`` it measured, with its stderr."""
    done = subprocess.run(
        [sys.executable, "-c", script, json.dumps(dict(args))], capture_output=True, text=True, timeout=600
    )
    if done.returncode != 0:
        raise RuntimeError(f"the memory probe of {what} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])
