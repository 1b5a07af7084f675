"""NumericInfo: the vector env's ``info`` as flat numeric arrays, for consumers that take nothing else.

torchrl's reader of vector infos (``GymWrapper`` over ``make_vec`` in ``SAME_STEP`` mode) builds one tensor spec per
key and fails on the nested ``info["rewards"]`` dict and on the string ``info["collision"]``. This wrapper
replaces them with ``reward_<term>`` arrays and an int ``collision`` code (``COLLISION_CODES``), leaving every
other key, and the observations, rewards and terminations, as they are.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper

#: ``info["collision"]`` names and the codes NumericInfo gives them (0: no collision).
COLLISION_CODES = {"": 0, "obstacle": 1, "threat": 2, "boundary": 3}


class NumericInfo(VectorWrapper):
    """A vector env whose ``info`` holds only flat numeric arrays (module docstring)."""

    def __init__(self, env: VectorEnv) -> None:
        super().__init__(env)

    @property
    def autoreset_mode(self):
        """The wrapped env's autoreset mode (torchrl reads it as an attribute)."""
        return self.env.metadata.get("autoreset_mode")

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, numeric_info(info)

    def step(self, actions):
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        return obs, rewards, terminated, truncated, numeric_info(info)


def numeric_info(info: dict) -> dict:
    """``info`` with ``rewards`` flattened to ``reward_<term>`` (and their ``_reward_<term>`` masks) and
    ``collision`` as ``COLLISION_CODES`` ints (an entry its ``_collision`` mask leaves out, None in
    ``final_info``, reads 0); nested ``final_info`` dicts the same way. ValueError naming an unknown name."""
    out = {}
    for key, value in info.items():
        if key in ("rewards", "_rewards"):
            continue
        if key == "collision":
            names = np.asarray(value, dtype=object).ravel().tolist()
            names = ["" if n is None else n for n in names]  # None: a copy masked out (``_collision`` False)
            unknown = sorted({str(n) for n in names if n not in COLLISION_CODES})
            if unknown:
                raise ValueError(f"info['collision'] holds {unknown}; known: {sorted(COLLISION_CODES)}")
            out[key] = np.array([COLLISION_CODES[n] for n in names], dtype=np.int64).reshape(np.shape(value))
        elif isinstance(value, dict):
            out[key] = numeric_info(value)
        else:
            out[key] = value
    for term, value in info.get("rewards", {}).items():
        out[f"{'_' if term.startswith('_') else ''}reward_{term.lstrip('_')}"] = value
    return out
