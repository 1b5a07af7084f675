"""The tiny ``train.fast`` run on the UAV core that ``tests/test_fast_train.py`` and ``tests/test_fast_resume.py``
both read; built once per pytest worker by the session fixture ``fast_uav_run`` (``tests/conftest.py``), since
compiling its programs is the costliest part of either file."""

import io

#: The settings its compiled rollout and update depend on (``tests/test_bench_scripts.py``'s smoke run of
#: ``bench/bench_fast_ppo.py`` uses them too, so the run's JAX compilation cache compiles those programs once)
SETS = ["n_envs=16", "hyperparams.n_steps=16", "hyperparams.batch_size=64", "hyperparams.n_epochs=2"]
TIMESTEPS, BANK_SIZE = 768, 32
#: 768 timesteps of 16 copies, a 32-episode bank, evaluations every 256 and checkpoints every 512 timesteps
RUN = [*(arg for item in [*SETS, "eval.episodes=3", "eval.freq=256", "checkpoint.freq=512"] for arg in ("--set", item)),
       "--timesteps", str(TIMESTEPS), "--bank-size", str(BANK_SIZE)]


def build_run(root):
    """The run, uninterrupted, in ``root/whole``: (env, jitted programs, bank cache, (run folder, result))."""
    from train import fast

    cache = root / "banks"
    args = fast.parse_args(["--out", str(root / "whole"), "--bank-cache", str(cache), *RUN])
    env = fast.core_env(args.config_dict, args.bank_size, cache)
    programs = fast.jitted(fast.fast_settings(args.config_dict), env, args.config_dict["eval"]["episodes"])
    result = fast.train_fast(args.config_dict, args.out, env, bank_size=args.bank_size, log=io.StringIO(),
                             programs=programs)
    return env, programs, cache, (args.out, result)
