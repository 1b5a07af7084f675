"""Shared test helpers for training runs: tiny configurations and a callback that kills a run."""

from stable_baselines3.common.callbacks import BaseCallback

from train.config import resolve

#: Settings that make any run tiny: a 16-unit net, no evaluation, no periodic checkpoints.
COMMON = ["policy_kwargs.net_arch=[16]", "eval.freq=0", "eval.episodes=1", "checkpoint.freq=0"]
#: Per algorithm, the smallest rollouts and buffers that still train.
TINY = {
    "ppo": ["hyperparams.n_steps=32", "hyperparams.batch_size=32", "hyperparams.n_epochs=1"],
    "a2c": ["hyperparams.n_steps=8"],
    "dqn": ["hyperparams.learning_starts=16", "hyperparams.buffer_size=500", "hyperparams.batch_size=16",
            "hyperparams.target_update_interval=16"],
    "sac": ["hyperparams.learning_starts=32", "hyperparams.buffer_size=500", "hyperparams.batch_size=16"],
    "td3": ["hyperparams.learning_starts=32", "hyperparams.buffer_size=500", "hyperparams.batch_size=16"],
}


def tiny(algo, action, timesteps, n_envs=1, extra=()):
    """A resolved tiny configuration; ``extra`` ``--set`` overrides come last."""
    return resolve(algo, action, timesteps=timesteps, n_envs=n_envs, sets=[*COMMON, *TINY[algo], *extra])


class Crash(BaseCallback):
    """Kills the run (an exception out of learn) once ``at`` timesteps have passed; ``close_logger`` first
    flushes its TensorBoard events to disk, as a killed process's would be."""

    def __init__(self, at, close_logger=False):
        super().__init__()
        self.at = at
        self.close_logger = close_logger

    def _on_step(self):
        if self.num_timesteps >= self.at:
            if self.close_logger:
                self.model.logger.close()
            raise KeyboardInterrupt("killed")
        return True
