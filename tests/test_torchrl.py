"""torchrl, next to SB3 and rl-zoo3: ``GymEnv`` on the registered id, ``GymWrapper`` over ``gym.make_vec`` (the
batched env and the sync one), and a few PPO updates from a torchrl collector."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode
from torchrl.envs import GymEnv, GymWrapper
from torchrl.envs.utils import check_env_specs

import uav_threat_env  # noqa: F401  (registers the env)
from uav_threat_env import ENV_ID
from uav_threat_env.vector import UAVSuddenThreatVectorEnv
from uav_threat_env.wrappers import COLLISION_CODES, NumericInfo, numeric_info


@pytest.fixture(autouse=True)
def one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_gym_env_makes_the_env_and_rolls_out():
    env = GymEnv(ENV_ID)  # torchrl passes frameskip=1 and retries without it on "unexpected keyword argument"
    check_env_specs(env)
    env.set_seed(0)
    rollout = env.rollout(500)  # stops at the episode's end
    assert rollout["next", "done"][-1].item() and not rollout["next", "done"][:-1].any()
    assert rollout["observation"].shape == (len(rollout), env.observation_spec["observation"].shape[-1])
    assert env.action_spec.shape == (2,) and float(env.action_spec.space.high.min()) == 1.0
    env.close()


def test_gym_env_frame_skip_repeats_the_action_in_torchrl():
    """frame_skip is torchrl's to apply (the env has no such keyword): two env steps per torchrl step."""
    env = GymEnv(ENV_ID, frame_skip=2)
    env.set_seed(1)
    env.rollout(3)
    assert env._env.unwrapped.steps == 3 * 2
    env.close()


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"])
def test_gym_wrapper_over_make_vec_rolls_out_across_episode_ends(mode):
    disabled = AutoresetMode.DISABLED  # torchrl refuses NEXT_STEP, gymnasium's default, and prefers DISABLED
    kwargs = dict(autoreset_mode=disabled) if mode == "vector_entry_point" else dict(
        vector_kwargs={"autoreset_mode": disabled})
    vector = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode=mode, **kwargs)
    assert isinstance(vector.unwrapped, UAVSuddenThreatVectorEnv) == (mode == "vector_entry_point")
    env = GymWrapper(vector)
    check_env_specs(env)
    env.set_seed(2)
    torch.manual_seed(0)  # the random actions come from torch's global RNG: the same whatever ran before
    rollout = env.rollout(300, break_when_any_done=False)  # torchrl resets ended copies by reset_mask
    assert rollout.batch_size == (3, 300)
    done = rollout["next", "done"].squeeze(-1)
    assert done.sum() >= 3  # episodes ended and the copies went on (8 here; 7-10 over torch seeds 0-5)
    restarted = rollout["observation"][:, 1:][done[:, :-1]]
    assert torch.all(restarted[:, 4] == 0.0)  # the step after an end starts a route: progress 0
    env.close()


def test_a_torchrl_collector_and_ppo_loss_train_a_few_steps():
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torch import nn
    from torchrl.collectors import Collector
    from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE

    torch.manual_seed(0)
    env = GymWrapper(gym.make_vec(ENV_ID, num_envs=2, autoreset_mode=AutoresetMode.DISABLED))
    env.set_seed(3)
    n_obs = env.observation_spec["observation"].shape[-1]
    actor_net = nn.Sequential(MLP(in_features=n_obs, out_features=4, num_cells=[32]), NormalParamExtractor())
    actor = ProbabilisticActor(TensorDictModule(actor_net, in_keys=["observation"], out_keys=["loc", "scale"]),
                               spec=env.action_spec, in_keys=["loc", "scale"], distribution_class=TanhNormal,
                               distribution_kwargs={"low": -1.0, "high": 1.0}, return_log_prob=True)
    critic = ValueOperator(MLP(in_features=n_obs, out_features=1, num_cells=[32]), in_keys=["observation"])
    advantage = GAE(gamma=0.99, lmbda=0.95, value_network=critic)
    loss = ClipPPOLoss(actor, critic)
    optimiser = torch.optim.Adam(loss.parameters(), lr=3e-4)
    before = [p.detach().clone() for p in loss.parameters()]
    collector = Collector(env, actor, frames_per_batch=128, total_frames=384)
    frames = 0
    for batch in collector:
        frames += batch.numel()
        with torch.no_grad():
            advantage(batch)
        terms = loss(batch.reshape(-1))
        total = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
        assert torch.isfinite(total)
        optimiser.zero_grad()
        total.backward()
        optimiser.step()
    collector.shutdown()
    assert frames == 384
    assert any(not torch.equal(a, b) for a, b in zip(before, loss.parameters()))
    assert all(np.isfinite(p.detach().numpy()).all() for p in loss.parameters())


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"])
def test_numeric_info_lets_torchrl_read_same_step_infos(mode):
    """Without it torchrl's SAME_STEP reader fails on the nested ``rewards`` and the string ``collision``; with it
    every info key arrives as a tensor, across episode ends."""
    def make():
        same_step = {"autoreset_mode": AutoresetMode.SAME_STEP}
        if mode == "sync":  # gymnasium's own vector envs take it through vector_kwargs
            return gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, vector_kwargs=same_step)
        return gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, **same_step)

    with pytest.raises(Exception):  # noqa: B017  (torchrl raises RuntimeError or KeyError by version)
        GymWrapper(make()).rollout(60, break_when_any_done=False)
    env = GymWrapper(NumericInfo(make()))
    env.set_seed(0)
    td = env.rollout(410, break_when_any_done=False)  # past the 400-step time limit: every copy's episode ends
    assert td["next", "done"].any(dim=1).all()
    keys = set(td["next"].keys())
    assert {"reward_progress", "reward_collision", "collision", "is_success", "min_clearance"} <= keys
    assert td["next", "collision"].dtype == torch.int64
    codes = set(td["next", "collision"].unique().tolist())
    assert codes <= set(COLLISION_CODES.values())
    total = sum(td["next", f"reward_{term}"] for term in ("progress", "goal", "collision", "control", "deviation"))
    assert torch.allclose(total.float(), td["next", "reward"].squeeze(-1), atol=1e-5)


def test_numeric_info_flattens_rewards_and_codes_collisions():
    info = {"rewards": {"progress": np.array([1.0, 2.0]), "_progress": np.array([True, True])},
            "_rewards": np.array([True, True]), "collision": np.array(["", "threat"], dtype=object),
            "final_info": {"collision": np.array([None, "boundary"], dtype=object)}, "cost": np.array([0.0, 3.0])}
    out = numeric_info(info)
    assert sorted(out) == ["_reward_progress", "collision", "cost", "final_info", "reward_progress"]
    assert out["collision"].tolist() == [0, 2] and out["final_info"]["collision"].tolist() == [0, 3]
    with pytest.raises(ValueError, match=r"holds \['smoke'\]; known"):
        numeric_info({"collision": np.array(["smoke"], dtype=object)})
