"""The map bank of the functional core: its disk cache (.npz, no pickle, keyed by configs and seeds), padding of
mixed configs, the errors that name what is refused, and that ``import uav_threat_env`` does not import jax."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uav_threat_env import EnvConfig
from uav_threat_env.functional import Core, build_bank, cached_bank, load_bank
from uav_threat_env.functional.bank import bank_key

ROOT = Path(__file__).resolve().parent.parent


def test_cached_bank_writes_once_then_loads_the_same_arrays(tmp_path):
    episodes = [(EnvConfig(), seed) for seed in range(3)]
    first = cached_bank(episodes, cache_dir=tmp_path)
    files = list(tmp_path.iterdir())
    assert [f.name for f in files] == [f"bank-{bank_key(episodes)}.npz"]
    stamp = files[0].stat().st_mtime_ns
    second = cached_bank(episodes, cache_dir=tmp_path)
    assert files[0].stat().st_mtime_ns == stamp  # loaded, not rebuilt
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a, b)
    with np.load(files[0], allow_pickle=False) as data:  # plain arrays: loads without pickle
        assert set(data.files) == set(first._fields)
    assert second.config_list() == [EnvConfig()]


def test_the_cache_key_follows_configs_and_seeds():
    base = [(EnvConfig(), 0), (EnvConfig(), 1)]
    keys = {bank_key(base), bank_key(base[:1]), bank_key([(EnvConfig(), 0), (EnvConfig(), 2)]),
            bank_key([(EnvConfig(num_obstacles=5), 0), (EnvConfig(), 1)])}
    assert len(keys) == 4 and bank_key(list(base)) == bank_key(base)


def test_a_file_that_is_not_a_bank_is_refused(tmp_path):
    np.savez(tmp_path / "other.npz", seeds=np.arange(3))
    with pytest.raises(ValueError, match="lacks"):
        load_bank(tmp_path / "other.npz")


def test_mixed_configs_are_padded_with_masks():
    bank = build_bank([(EnvConfig(num_obstacles=3, num_static_threats=1), 0),
                       (EnvConfig(num_obstacles=6, num_static_threats=2, num_dynamic_threats=1), 1)])
    assert bank.obstacles.shape[1] == 6 and bank.trigger.shape[1] == 3
    assert bank.n_obstacles.tolist() == [3, 6] and bank.n_threats.tolist() == [1, 3]
    assert not bank.obstacles[0, 3:].any() and np.isinf(bank.trigger[0, 1:]).all()
    assert len(bank.config_list()) == 2 and bank.configs.tolist() == [0, 1]
    assert (bank.points[0, bank.n_points[0]:] == bank.points[0, bank.n_points[0] - 1]).all()


def test_configs_with_other_step_constants_do_not_share_a_bank():
    with pytest.raises(ValueError, match="EnvConfig.dt differs"):
        build_bank([(EnvConfig(), 0), (EnvConfig(dt=0.05), 1)])


def test_time_triggers_are_refused_by_name():
    with pytest.raises(ValueError, match="trigger_mode='time'"):
        build_bank([(EnvConfig(trigger_mode="time"), 0)])


@pytest.mark.parametrize("field", ["lidar_rays", "approach_threats"])
def test_the_optional_observation_slots_are_refused_by_name(field):
    bank = build_bank([(EnvConfig(**{field: 8}), 0)])
    with pytest.raises(ValueError, match=f"{field}=8"):
        Core(bank, dtype="float32")


def test_bad_arguments_name_the_value():
    bank = build_bank([(EnvConfig(), 0)])
    with pytest.raises(ValueError, match="dtype must be float64 or float32"):
        Core(bank, dtype="int32")
    with pytest.raises(ValueError, match="max_episode_steps"):
        Core(bank, dtype="float32", max_episode_steps=0)
    with pytest.raises(ValueError, match="seeds must be integers >= 0"):
        build_bank([(EnvConfig(), -1)])
    with pytest.raises(ValueError, match="at least one episode"):
        build_bank([])


def test_float64_without_64_bit_jax_is_refused():
    bank = build_bank([(EnvConfig(), 0)])
    with pytest.raises(ValueError, match="jax_enable_x64"):
        Core(bank, dtype="float64")


def test_importing_the_env_package_does_not_import_jax():
    code = ("import sys, gymnasium as gym, uav_threat_env; gym.make('UAVSuddenThreat-v0').reset(seed=0); "
            "gym.make_vec('UAVSuddenThreat-v0', num_envs=2).reset(seed=0); print('jax' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"
