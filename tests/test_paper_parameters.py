"""CostParameters: the defaults are the paper's, bad values name their field, JSON round trip, old metadata."""

import json
import math

import pytest

from baselines.agents.wrappers import settings_parameters
from baselines.planners import paper as P
from baselines.planners.paper.pilot import ClusterPilot


def test_defaults_are_the_papers_constants():
    p = P.CostParameters()
    assert p == P.PAPER_PARAMETERS
    assert (p.sigma, p.weights, p.a_lat_max, p.k_safe, p.v_k) == (P.SIGMA, P.PAPER_WEIGHTS, P.A_LAT_MAX, P.K_SAFE,
                                                                   P.V_K)
    assert p.theta_max == math.pi / 2 and p.moving_threats == "current" and p.num_points == P.DEFAULT_NUM_POINTS


@pytest.mark.parametrize("field, value, fragment", [
    ("num_points", 1, "num_points must be an integer >= 2"),
    ("num_points", 2.0, "num_points must be an integer >= 2"),
    ("coherence_points", True, "coherence_points must be an integer >= 2"),
    ("sigma", 0.0, "sigma must be > 0.0"),
    ("sigma", "x", "sigma must be a real number"),
    ("filter_sigma", float("nan"), "filter_sigma must be finite"),
    ("a_max", -1.0, "a_max must be > 0.0"),
    ("k_safe", -0.1, "k_safe must be >= 0.0"),
    ("lambda1", 0.7, r"lambda1 \+ lambda2 must equal 1"),
    ("theta_max", 4.0, r"theta_max must be in \[0, pi\]"),
    ("weights", (0.5, 0.5, 0.5), "weights must be 4 numbers"),
    ("weights", (0.7, 0.15, 0.1, 0.1), "weights must sum to 1"),
    ("normalisation", "gauss", "normalisation must be one of 'standard', 'printed', 'unit_sum'"),
    ("coherence_span", "all", "coherence_span must be one of"),
    ("moving_threats", "future", "moving_threats must be one of 'current', 'predicted'"),
])
def test_bad_values_name_the_field_and_range(field, value, fragment):
    with pytest.raises(ValueError, match=fragment):
        P.CostParameters(**{field: value})


def test_values_are_normalised_and_frozen():
    p = P.CostParameters(weights=[0.7, 0.1, 0.1, 0.1], sigma=1, theta_max=None)
    assert p.weights == (0.7, 0.1, 0.1, 0.1) and isinstance(p.sigma, float) and p.theta_max is None
    with pytest.raises(AttributeError):
        p.sigma = 2.0


def test_json_round_trip():
    p = P.CostParameters(moving_threats="predicted", weights=(0.4, 0.2, 0.2, 0.2), theta_max=None, num_points=31)
    assert P.CostParameters.from_dict(json.loads(json.dumps(p.to_dict()))) == p


def test_from_dict_rejects_unknown_keys_and_non_dicts():
    with pytest.raises(ValueError, match=r"unknown cost parameters \['v0'\]"):
        P.CostParameters.from_dict({"v0": 8.0})
    with pytest.raises(TypeError, match="must be a dict"):
        P.CostParameters.from_dict([("sigma", 1.0)])


def test_wrapper_settings_old_and_new():
    old = {"n_candidates": 17, "margin": 0.5, "observe_costs": True, "cost_options": {"moving_threats": "predicted"}}
    new = {**{k: v for k, v in old.items() if k != "cost_options"},
           "parameters": P.CostParameters(moving_threats="predicted").to_dict()}
    assert settings_parameters(old) == settings_parameters(new) == P.CostParameters(moving_threats="predicted")


def test_pilot_takes_only_parameters():
    parameters = P.CostParameters(moving_threats="predicted")
    assert ClusterPilot(parameters=parameters).parameters is parameters
    with pytest.raises(TypeError, match="cost_options"):
        ClusterPilot(cost_options={"sigma": 1.0})  # the untyped dict is gone; old zips convert via settings
    with pytest.raises(TypeError, match="must be a CostParameters"):
        ClusterPilot(parameters={"sigma": 1.0})
