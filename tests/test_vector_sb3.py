"""train.batched_vec_env: the SB3 VecEnv over the batched env gives the DummyVecEnv's episodes (same seeds,
observations, rewards, dones, terminal observations, Monitor's episode info), trains PPO under VecNormalize,
and ``python -m train --vec batched`` builds it (and refuses the candidate action)."""

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize
from training import tiny

from train import __main__ as cli
from train.batched_vec_env import BatchedVecEnv
from train.envs import make_venv
from train.trainer import train

KWARGS = dict(num_static_threats=1, num_dynamic_threats=1, dynamic_mode="mixed", max_episode_steps=50)


def test_same_episodes_as_make_vec_env_dummy():
    dummy = make_venv("continuous", KWARGS, {}, 3, 7, "dummy")
    batched = make_venv("continuous", KWARGS, {}, 3, 7, "batched")
    assert isinstance(batched, BatchedVecEnv)
    assert np.array_equal(dummy.reset(), batched.reset())
    rng = np.random.default_rng(7)
    ended = truncated = 0
    for _ in range(250):
        action = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        (oa, ra, da, ia), (ob, rb, db, ib) = dummy.step(action), batched.step(action)
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb) and np.array_equal(da, db)
        assert ra.dtype == rb.dtype and da.dtype == db.dtype
        for a, b in zip(ia, ib):
            assert sorted(a) == sorted(b)
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"] and a["collision"] == b["collision"]
            assert a["rewards"] == b["rewards"] and a["is_success"] == b["is_success"]
            if "terminal_observation" in a:
                assert np.array_equal(a["terminal_observation"], b["terminal_observation"])
                assert (a["episode"]["r"], a["episode"]["l"]) == (b["episode"]["r"], b["episode"]["l"])
                ended += 1
                truncated += a["TimeLimit.truncated"]
    assert ended >= 6 and truncated >= 1
    assert batched.get_attr("render_mode") == [None] * 3
    assert [v.route_s for v in batched.env_method("planner_view")] == \
        [v.route_s for v in dummy.env_method("planner_view")]
    assert batched.env_is_wrapped(VecNormalize) == [False] * 3


def test_ppo_learns_on_it_under_vec_normalize():
    torch.set_num_threads(1)
    venv = VecNormalize(BatchedVecEnv(4, KWARGS), gamma=0.99)
    venv.seed(0)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, policy_kwargs={"net_arch": [16]},
                device="cpu", seed=0)
    model.learn(256)
    assert model.num_timesteps >= 256
    assert venv.obs_rms.count > 256 and np.all(np.isfinite(venv.obs_rms.mean))
    assert len(model.ep_info_buffer) > 0  # Monitor's episode info reached SB3's logger


def test_the_trainer_runs_with_vec_batched(tmp_path):
    config = tiny("ppo", "continuous", 64, n_envs=2, extra=["vec_env=batched", "eval.freq=32"])
    model = train(config, tmp_path)
    assert model.num_timesteps >= 64 and isinstance(model.get_env().venv, BatchedVecEnv)
    assert (tmp_path / "model.vecnormalize.pkl").is_file()


def test_cli_vec_option(tmp_path, capsys):
    args = cli.parse_args(["--algo", "ppo", "--action", "continuous", "--vec", "batched", "--n-envs", "3",
                           "--out", str(tmp_path / "run")])
    assert args.config_dict["vec_env"] == "batched" and args.config_dict["n_envs"] == 3
    for vec, fragment in (("batched", "candidate-action wrapper plans per env and cannot be batched"),
                          ("threads", "must be one of dummy, subproc, batched, got 'threads'")):
        with pytest.raises(SystemExit) as exit_:
            cli.parse_args(["--algo", "ppo", "--action", "candidate" if vec == "batched" else "continuous",
                            "--vec", vec, "--out", str(tmp_path / "bad")])
        assert exit_.value.code == 2 and fragment in capsys.readouterr().err
