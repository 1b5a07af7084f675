"""Replays action sequences on the functional core in float64, for ``tests/test_functional_core.py``, which runs
this file in a subprocess so that its XLA flags (no fused multiply-adds) and 64-bit mode cannot meet the test
session's own JAX:

    JAX_ENABLE_X64=1 XLA_FLAGS=--xla_cpu_max_isa=AVX python tests/functional_replay.py BANK.npz ACTIONS.npy OUT.npz

(a fourth argument ``float32`` replays in float32, for measuring its drift). Row i of the bank is replayed
with ``ACTIONS[i]`` (E, L, 2): the first observation and info, then per step ``Core.step_to``'s observation
(``info["final_obs"]``), info, reward, termination and time limit (past an episode's end it has started the row
again: read each episode's first steps only). OUT holds the arrays flattened by key path ("obs",
"info/rewards/progress", ...).
"""

import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from uav_threat_env.functional import Core, load_bank, strict_float_math


def replay(core: Core, actions: np.ndarray) -> dict:
    params = core.params

    def one(row, acts):
        state, obs0 = core.reset_to(row, params)

        def body(st, action):  # one step_to per step (the trainer's step): its info holds the step's observation
            st, _, reward, terminated, truncated, info = core.step_to(st, action, row, params)
            obs = info.pop("final_obs")
            del info["bank_row"]
            return st, {"obs": obs, "info": info, "reward": reward, "terminated": terminated, "truncated": truncated}

        return {"obs0": obs0, "info0": core.info(state, params), **jax.lax.scan(body, state, acts)[1]}

    out = jax.jit(jax.vmap(one))(jnp.arange(actions.shape[0]), jnp.asarray(actions))
    flat = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(out)[0]:
        flat["/".join(str(getattr(k, "key", k)) for k in path)] = np.asarray(leaf)
    return flat


def main(bank_path: str, actions_path: str, out_path: str, dtype: str = "float64") -> None:
    if dtype == "float64" and not strict_float_math():
        raise SystemExit("XLA contracts multiply-adds here: run with XLA_FLAGS=--xla_cpu_max_isa=AVX")
    core = Core(load_bank(bank_path), dtype=getattr(jnp, dtype))
    np.savez(out_path, **replay(core, np.load(actions_path)))


def replay_in_subprocess(folder: Path, dtype: str = "float64") -> dict:
    """Run this file on ``folder``'s ``bank.npz`` and ``actions.npy`` in a subprocess: float64 without fused
    multiply-adds, or float32 with XLA's default flags (the training build); its output arrays by key."""
    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
           "XLA_FLAGS": "--xla_force_host_platform_device_count=1"}
    if dtype == "float64":
        env.update(JAX_ENABLE_X64="1", XLA_FLAGS="--xla_cpu_max_isa=AVX " + env["XLA_FLAGS"])
    else:
        env.pop("JAX_ENABLE_X64", None)
    out = folder / f"out_{dtype}.npz"
    subprocess.run([sys.executable, __file__, str(folder / "bank.npz"), str(folder / "actions.npy"), str(out),
                    dtype], env=env, check=True, cwd=root)
    with np.load(out, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


if __name__ == "__main__":
    main(*sys.argv[1:])
