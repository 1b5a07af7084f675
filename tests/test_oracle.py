"""The feasibility oracle: finds a flight where one exists, proves none on a walled route, caps its work."""

import csv

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from baselines.bench import oracle
from baselines.bench.oracle import Maneuver, SearchLimits, search
from baselines.bench.suites import get_suite
from uav_threat_env import ENV_ID
from uav_threat_env.threats import ThreatSpec, schedule_from_specs


def _static_episode():
    suite = get_suite("static")
    env = gym.make(ENV_ID, **suite.env_kwargs(0))
    env.reset(seed=suite.seeds(1)[0])
    return env


def test_finds_a_flight_that_replays_to_the_goal_and_waits_for_the_threat():
    env = _static_episode()
    result = search(env)
    assert result.status == "feasible" and result.depth >= 1
    assert env.unwrapped.steps == 0  # the env itself was not flown
    u = env.unwrapped
    follower = RouteFollowPolicy(env)
    ended = []
    for action in result.actions:
        if np.isnan(u.appear_time[0]):  # before the threat appears it flies as the route-follower does
            assert np.allclose(action, follower.predict(None)[0], atol=1e-6)
        _, _, terminated, _, info = env.step(np.asarray(action))
        ended.append(terminated)
    assert info["is_success"] and ended.index(True) == len(ended) - 1


def _walled_episode():
    """A line of static threats across the whole map, 25 m down the route, there from the start."""
    env = gym.make(ENV_ID, num_static_threats=0, num_dynamic_threats=0)
    env.reset(seed=5)
    u = env.unwrapped
    wall = [ThreatSpec("static", 0.0, 25.0, 3.0, lateral=lateral) for lateral in np.arange(-150.0, 151.0, 5.0)]
    u.schedule = schedule_from_specs(u.config, u.world.route, wall)
    u._start_episode()
    u._first_observation()
    return env


def test_reports_a_walled_route_infeasible():
    env = _walled_episode()
    assert env.unwrapped.planner_view().threats.shape[0] > 0  # the wall is there from the start
    limits = SearchLimits(top=1, backtrack=(10,), max_rollouts=400)
    result = search(env, limits)
    assert result.status == "infeasible" and result.depth == -1 and result.actions == ()
    assert result.rollouts < limits.max_rollouts


def test_a_spent_budget_is_unknown_not_infeasible():
    result = search(_static_episode(), SearchLimits(max_rollouts=2))
    assert result.status == "unknown" and result.rollouts == 2


def test_search_refuses_an_env_already_flown_and_bad_limits():
    env = _static_episode()
    env.step(np.zeros(2))
    with pytest.raises(ValueError, match="just reset"):
        search(env)
    with pytest.raises(ValueError, match="max_rollouts >= 1"):
        SearchLimits(max_rollouts=0)
    with pytest.raises(ValueError, match="route-follower"):
        SearchLimits(maneuvers=(Maneuver(0.0, 1.0, 5),))


def test_command_line_writes_one_row_per_episode(tmp_path, capsys):
    results = oracle.main(["--suites", "static", "--episodes", "2", "--oracles", "oracle-foresight", "--out",
                           str(tmp_path)])
    with open(tmp_path / "oracle.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["episode"] for r in rows] == ["0", "1"] and tuple(rows[0]) == oracle.COLUMNS
    assert {r["status"] for r in rows} <= set(oracle.STATUSES) and {r["oracle"] for r in rows} == {"oracle-foresight"}
    assert [int(r["seed"]) for r in rows] == get_suite("static").seeds(2, split="test")
    assert results[0]["suite"] == "static-v1" and results[0]["episodes"] == 2
    assert "| oracle-foresight | static-v1 | 2 |" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--suites", "lunar"], "unknown suite 'lunar'"),
    (["--episodes", "0"], "--episodes must be >= 1"),
    (["--max-rollouts", "0"], "--max-rollouts must be >= 1"),
    (["--workers", "0"], "--workers must be in"),
])
def test_bad_input_exits_2_before_work(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        oracle.main([*argv, "--out", str(tmp_path / "out")])
    assert stop.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out" / "oracle.csv").exists()


def test_a_later_stage_searches_where_an_earlier_one_gave_up():
    starved = search(_static_episode(), SearchLimits(max_rollouts=1))
    staged = search(_static_episode(), (SearchLimits(max_rollouts=1), SearchLimits()))
    alone = search(_static_episode(), SearchLimits())
    assert starved.status == "unknown" and staged.status == alone.status == "feasible"
    assert staged.rollouts == 1 + alone.rollouts and staged.actions == alone.actions


# --- the causal oracle: no foreknowledge of threats still to appear -----------------------------------
def _scene(with_wall: bool):
    """A static threat on the route (appears at 20 m of progress, 20 m ahead) and, with ``with_wall``, a wall of
    static threats on its right from 5.5 m out, appearing 5 m before them (at 35 m): dodging right is what one
    sees first, and only foreknowledge of the wall sends the UAV left."""
    env = gym.make(ENV_ID, num_static_threats=0, num_dynamic_threats=0)
    env.reset(seed=5)
    u = env.unwrapped
    specs = [ThreatSpec("static", 20.0, 20.0, 3.0)]
    if with_wall:
        specs += [ThreatSpec("static", 35.0, 5.0, 3.0, lateral=-lateral) for lateral in np.arange(5.5, 60.0, 5.0)]
    u.schedule = schedule_from_specs(u.config, u.world.route, specs)
    u._start_episode()
    u._first_observation()
    return env


def _steps_until_wall(actions) -> int:
    """The step after which the wall has appeared when ``actions`` are flown in the walled scene."""
    env = _scene(True)
    for k, action in enumerate(actions):
        env.step(np.asarray(action))
        if env.unwrapped._next_threat > 1:
            return k + 1
    raise AssertionError("the wall never appeared")


def test_foresight_solves_the_walled_scene_and_the_causal_oracle_cannot():
    foresight = search(_scene(True))
    assert foresight.status == "feasible"
    env = _scene(True)
    for action in foresight.actions:
        _, _, terminated, _, info = env.step(np.asarray(action))
    assert info["is_success"]
    causal = oracle.causal_search(_scene(True))
    assert causal.status == "infeasible" and causal.actions == () and causal.flown
    assert _scene(True).unwrapped.steps == 0


def test_the_causal_oracle_decides_before_an_appearance_as_if_the_threat_did_not_exist():
    blind = oracle.causal_search(_scene(False))  # the same scene, the wall never there
    walled = oracle.causal_search(_scene(True))
    assert blind.status == "feasible"
    k = _steps_until_wall(walled.flown)
    assert walled.flown[:k] == blind.actions[:k]  # nothing it did before the wall depends on the wall
    # the foresight oracle's flight does: it leaves the other way before the wall exists
    seen = search(_scene(True))
    unseen = search(_scene(False))
    k = _steps_until_wall(seen.actions)
    assert seen.actions[:k] != unseen.actions[:k]


def test_both_oracles_agree_where_nothing_is_hidden():
    # one threat: once it has appeared there is no future to know
    foresight, causal = search(_static_episode()), oracle.causal_search(_static_episode())
    assert foresight.status == causal.status == "feasible" and causal.actions == causal.flown


def test_command_line_runs_the_oracles_asked_for(tmp_path, capsys):
    results = oracle.main(["--suites", "static", "--episodes", "1", "--oracles", "oracle-causal", "--split",
                           "validation", "--out", str(tmp_path)])
    assert [(r["oracle"], r["suite"]) for r in results] == [("oracle-causal", "static-v1")]
    with pytest.raises(SystemExit) as stop:
        oracle.main(["--oracles", "oracle-psychic", "--out", str(tmp_path / "x")])
    assert stop.value.code == 2
    assert "unknown oracle 'oracle-psychic'; valid: oracle-foresight, oracle-causal" in capsys.readouterr().err
