"""The feasibility oracle: finds a flight where one exists, proves none on a walled route, caps its work."""

import csv

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines import oracle
from baselines.oracle import Maneuver, SearchLimits, search
from baselines.policies import RouteFollowPolicy
from baselines.suites import get_suite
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
    results = oracle.main(["--suites", "static", "--episodes", "2", "--out", str(tmp_path)])
    with open(tmp_path / "oracle.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["episode"] for r in rows] == ["0", "1"] and tuple(rows[0]) == oracle.COLUMNS
    assert {r["status"] for r in rows} <= set(oracle.STATUSES)
    assert results[0]["suite"] == "static-v1" and results[0]["episodes"] == 2
    assert "| static-v1 | 2 |" in capsys.readouterr().out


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
