"""python -m train.sweep: bad input stopped before Ray starts, and a two-trial sweep on a local Ray that
trains, reports its evaluations to Tune, writes its table and plot, and restores."""

import csv

import pytest
import ray
import yaml
from training import COMMON, TINY

from baselines.agents.sb3_policy import check_model
from train import sweep

BASE = ["--algo", "ppo", "--action", "continuous", "--timesteps", "1024", "--n-envs", "1",
        *[arg for item in [*COMMON, *TINY["ppo"], "hyperparams.n_steps=64", "hyperparams.batch_size=64",
                           "eval.freq=512", "eval.episodes=2"] for arg in ("--set", item)]]


@pytest.mark.parametrize("args, fragment", [
    (["--seeds", "0", "--grid", "hyperparams.learnin_rate=1e-3"], "takes no hyperparameter(s) ['learnin_rate']"),
    (["--seeds", "0", "--grid", "optimiser.lr=1e-3"], "unknown key 'optimiser'"),
    (["--seeds", "0", "--grid", "hyperparams.learning_rate=3e-4,fast"],
     "hyperparams.learning_rate must be a number > 0 or lin_<number > 0>, got 'fast'"),
    (["--seeds", "0", "--grid", "n_envs=1,two"], "n_envs (--n-envs) must be an integer >= 1, got 'two'"),
    (["--seeds", ","], "--seeds names no seed"),
    (["--seeds", "0,0"], "--seeds: '0' is repeated"),
    (["--seeds", "0", "--grid", "hyperparams.gamma"], "--grid takes KEY=V1,V2"),
    (["--seeds", "0", "--search", "bayes"], "unknown --search 'bayes'; valid: grid, optuna"),
    (["--seeds", "0", "--grid", "hyperparams.gamma=0.9", "--search", "optuna"], "--search optuna needs --samples"),
    (["--seeds", "0", "--scheduler", "hyperband"], "unknown --scheduler 'hyperband'; valid: none, asha"),
    (["--seeds", "0", "--address", "127.0.0.1:1"], "cannot connect to --address '127.0.0.1:1': nothing answers"),
])
def test_bad_sweep_input_exits_2_naming_it_before_any_trial(args, fragment, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        sweep.main([*BASE, *args, "--out", str(tmp_path / "sweep")])
    assert exit_info.value.code == 2
    assert fragment in capsys.readouterr().err
    assert not (tmp_path / "sweep").exists() and not ray.is_initialized()


def test_resume_needs_a_sweep(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        sweep.main(["--resume", "--out", str(tmp_path)])
    assert exit_info.value.code == 2 and "holds no sweep" in capsys.readouterr().err


def test_grid_values():
    assert sweep.parse_grid(["hyperparams.learning_rate=3e-4,lin_1e-3", "policy_kwargs.net_arch=[16],[32, 32]"]) \
        == {"hyperparams.learning_rate": [3e-4, "lin_1e-3"], "policy_kwargs.net_arch": [[16], [32, 32]]}


def test_a_trial_that_never_started_is_a_failed_row(tmp_path):
    """Tune gives a trial that failed before its first report no config and no metrics."""
    from types import SimpleNamespace

    never = SimpleNamespace(config=None, metrics=None, error=RuntimeError("import failed"),
                            path=str(tmp_path / "tune" / "run_trial_x"))
    ran = SimpleNamespace(config={"seed": 3, "grid": {"hyperparams.gamma": 0.9}}, metrics={"trial_id": "t1"},
                          error=None, path=str(tmp_path / "tune" / "t1"))
    rows = sweep.summarise({"out": str(tmp_path), "grid": {"hyperparams.gamma": [0.9]}, "seeds": [3]}, [ran, never])
    assert [(row["trial"], row["status"], row["seed"]) for row in rows] == \
        [("t1", "stopped", 3), ("run_trial_x", "error", "")]
    assert (tmp_path / "results.csv").is_file() and (tmp_path / "sweep.png").is_file()


def test_optuna_runs_each_sampled_configuration_for_every_seed(tmp_path):
    from ray.tune.search import Repeater
    from ray.tune.search.repeater import TRIAL_INDEX

    args = sweep.parse_args([*BASE, "--seeds", "3,5", "--grid", "hyperparams.gamma=0.9,0.99", "--search", "optuna",
                             "--samples", "4", "--scheduler", "asha", "--out", str(tmp_path)])
    _, space, config = sweep._tune_setup(args.sweep)
    assert isinstance(config.search_alg, Repeater) and config.search_alg.repeat == 2 and config.num_samples == 8
    assert config.scheduler._max_t == 1024 and list(space["grid"]) == ["hyperparams.gamma"]
    assert [sweep.trial_seed({TRIAL_INDEX: i}, args.sweep["seeds"]) for i in (0, 1)] == [3, 5]


def _read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_a_two_seed_sweep_writes_runs_table_and_plot_and_restores(ray_cluster, tmp_path):
    out = tmp_path / "sweep"
    rows = sweep.main([*BASE, "--seeds", "0,1", "--grid", "hyperparams.learning_rate=1e-3", "--out", str(out)])
    assert [(r["seed"], r["status"]) for r in rows] == [(0, "done"), (1, "done")]
    table = _read(out / "results.csv")
    assert [(r["seed"], r["hyperparams.learning_rate"], r["timesteps"]) for r in table] == \
        [("0", "0.001", "1024"), ("1", "0.001", "1024")]
    for row in table:
        assert float(row["best_eval_success"]) >= float(row["final_eval_success"]) >= 0
        assert float(row["wall_time_s"]) > 0
        run = out / "trials" / row["trial"]
        config = yaml.safe_load((run / "config.yaml").read_text())
        assert config["seed"] == int(row["seed"]) and config["hyperparams"]["learning_rate"] == 1e-3
        assert check_model(run / "model.zip")["algo"] == "ppo"
        assert any((run / "tb").rglob("events.out.tfevents.*"))
    markdown = (out / "results.md").read_text().splitlines()
    assert len(markdown) == 4 and "hyperparams.learning_rate" in markdown[0]
    assert (out / "sweep.png").stat().st_size > 10_000
    # every evaluation reached Tune as it was made: 512 and the final one at 1024
    progress = sorted((out / "tune").glob("*/progress.csv"))
    assert len(progress) == 2
    for path in progress:
        assert [r["timesteps"] for r in _read(path)] == ["512", "1024"]
    # restored, the finished sweep runs nothing again and writes the same table
    models = {p: p.stat().st_mtime_ns for p in (out / "trials").glob("*/model.zip")}
    again = sweep.main(["--resume", "--out", str(out)])
    assert [(r["trial"], r["seed"]) for r in again] == [(r["trial"], int(r["seed"])) for r in table]
    assert {p: p.stat().st_mtime_ns for p in (out / "trials").glob("*/model.zip")} == models
