"""Rules of DAgger (``train.imitate``): the mixing schedule (expert with probability 0.5^i, decided per step
by the run's random stream), every visited state labelled by the expert, episodes carried across calls, the
aggregated dataset, and the evaluation statistics (rewound episodes; success, returns and lengths)."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

import baselines.agents.policies
from train import imitate
from train.envs import make_venv

TINY = ["policy_kwargs.net_arch=[16]", "eval.episodes=2", "env_suite=static"]


class Counter(gym.Env):
    """Observation: the step count in the episode; episodes end after ``length`` steps."""

    observation_space = gym.spaces.Box(-1e6, 1e6, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def __init__(self, length=7):
        self.length, self.t, self.flown = length, 0, []

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return np.array([0.0], np.float32), {}

    def step(self, action):
        self.flown.append(np.asarray(action, dtype=np.float32).copy())
        self.t += 1
        return np.array([self.t], np.float32), 0.0, self.t >= self.length, False, {}


class Labeller:
    """An expert labelling observation o with (1, o)."""

    made = 0

    def __init__(self, env):
        Labeller.made += 1

    def predict(self, obs, *args, **kwargs):
        return np.array([1.0, float(obs[0])], np.float32), None


@pytest.fixture()
def expert(monkeypatch):
    Labeller.made = 0
    monkeypatch.setattr(baselines.agents.policies, "make_policy", lambda name, env: Labeller(env))


def _learner(obs):
    return np.array([-1.0, -float(obs[0])], np.float32)


@pytest.mark.parametrize("beta", [0.5, 0.25, 0.125])
def test_each_step_flies_the_expert_with_probability_beta_drawn_from_the_runs_stream(expert, beta):
    env = Counter()
    stream = imitate.ExpertStream(env, "anything")
    obs, labels = stream.collect(_learner, 40, beta, np.random.default_rng(9))
    ref = np.random.default_rng(9)
    expert_steps = [ref.random() < beta for _ in range(40)]
    flown = np.array(env.flown)
    assert (flown[:, 0] == 1.0).tolist() == expert_steps  # the expert's action exactly where the draw < beta
    assert labels[:, 0].tolist() == [1.0] * 40 and np.array_equal(labels[:, 1], obs[:, 0])  # all labelled
    assert np.array_equal(np.abs(flown[:, 1]), obs[:, 0])  # the action taken in each recorded state


def test_episodes_go_on_across_calls_and_each_gets_a_fresh_expert(expert):
    env = Counter(length=7)
    stream = imitate.ExpertStream(env, "anything")
    first, _ = stream.collect(_learner, 5, 1.0, np.random.default_rng(0))
    second, _ = stream.collect(_learner, 12, 1.0, np.random.default_rng(0))
    # steps 0..4, then 5, 6 of the same episode, then a new one from 0
    assert first[:, 0].tolist() == [0, 1, 2, 3, 4]
    assert second[:, 0].tolist() == [5, 6, 0, 1, 2, 3, 4, 5, 6, 0, 1, 2]
    assert stream.episodes == 2 and Labeller.made == 3


def test_the_run_mixes_with_one_half_to_the_iteration_and_logs_the_evaluation_statistics(expert, tmp_path,
                                                                                         monkeypatch):
    betas = []
    collect = imitate.ExpertStream.collect

    def recording(self, act, steps, beta, rng):
        betas.append(beta)
        return collect(self, act, steps, beta, rng)

    outcomes = iter([([1.0, 3.0], [10, 20], [0.0, 1.0]), ([2.0, 2.0], [5, 7], [1.0, 1.0]),
                     ([0.0, 4.0], [9, 9], [0.0, 0.0])])
    monkeypatch.setattr(imitate.ExpertStream, "collect", recording)
    counts = []

    def evaluate(model, eval_env, episodes):
        counts.append(eval_env.obs_rms.count)  # the statistics the evaluation normalises with
        return next(outcomes)

    monkeypatch.setattr(imitate, "evaluate", evaluate)
    args = imitate.parse_args(["--expert", "paper", "--iterations", "3", "--steps", "30", "--epochs", "1",
                               "--out", str(tmp_path / "run"), *[f"--set={s}" for s in TINY]])
    summary = imitate.imitate(args.config, args.out, args.expert, args.iterations, args.steps, args.epochs)
    assert betas == [1.0, 0.5, 0.25]
    its = summary["iterations"]
    assert [it["beta"] for it in its] == [1.0, 0.5, 0.25]
    assert [it["samples"] for it in its] == [30, 60, 90]  # the dataset aggregates
    assert [it["eval_success_rate"] for it in its] == [0.5, 1.0, 0.0]
    # refitted to the aggregated dataset before each evaluation (VecNormalize starts its count at 1e-4)
    assert counts == pytest.approx([30 + 1e-4, 60 + 1e-4, 90 + 1e-4])
    with np.load(args.out / "eval" / "evaluations.npz") as log:
        assert log["timesteps"].tolist() == [30, 60, 90]
        assert log["results"].tolist() == [[1.0, 3.0], [2.0, 2.0], [0.0, 4.0]]
        assert log["ep_lengths"].tolist() == [[10, 20], [5, 7], [9, 9]]
        assert log["successes"].tolist() == [[0.0, 1.0], [1.0, 1.0], [0.0, 0.0]]


class Straight:
    """A model flying straight on: SB3's predict signature."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 2), np.float32), state


def _by_hand(venv, episodes):
    """Returns, lengths and successes of ``episodes`` episodes of ``Straight`` on the rewound ``venv``."""
    venv.env_method("rewind")
    venv.reset()
    out = ([], [], [])
    total, length = 0.0, 0
    while len(out[0]) < episodes:
        _, reward, done, info = venv.step(np.zeros((1, 2), np.float32))
        total, length = total + float(reward[0]), length + 1
        if done[0]:
            for column, value in zip(out, (total, length, float(info[0]["is_success"]))):
                column.append(value)
            total, length = 0.0, 0
    return out


def test_evaluation_rewinds_its_episodes_and_reports_each_ones_return_length_and_success():
    from train.envs import eval_seeds

    venv = make_venv("continuous", {"num_static_threats": 0, "num_obstacles": 4}, {}, 1, None, "dummy",
                     seeds=eval_seeds(4))
    assert isinstance(venv, DummyVecEnv)
    returns, lengths, successes = imitate.evaluate(Straight(), venv, 4)
    again = imitate.evaluate(Straight(), venv, 4)
    assert (returns, lengths, successes) == again  # rewound: the same three episodes
    hand = _by_hand(venv, 4)
    assert returns == pytest.approx(hand[0]) and lengths == hand[1] and successes == hand[2]
    assert len(successes) == 4 and 0.0 < sum(successes) < 4.0  # some straight flights reach the goal, not all
