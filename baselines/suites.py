"""Frozen benchmark suites: named, versioned env configurations with fixed seed lists.

Seed ranges are reserved so that no benchmark episode is ever a training or evaluation episode:

| range | use |
|---|---|
| [0, 1 000 000) | training (``train`` draws its env seeds here) |
| [1 000 000, 1 100 000) | the EvalCallback's evaluation suite during training |
| [2 000 000, 3 000 000) | benchmark suites, 100 000 seeds each, by suite index |

A suite's name carries its version (``static-v1``); changing a definition bumps the version, so results
from different definitions are never mixed. The command line takes the base name (``static``).

``crossing``, ``fast`` and ``dense`` exist to separate planners: each was tuned as hard as two checks allow,
route-follow failing at least 95 % of its episodes and the feasibility oracle (``python -m baselines.oracle``)
finding a flight in at least 95 %, so that a planner's failures there are the planner's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

TRAIN_SEEDS = range(0, 1_000_000)
EVAL_SEEDS = range(1_000_000, 1_100_000)
BENCHMARK_SEED_BASE = 2_000_000
SEEDS_PER_SUITE = 100_000


@dataclass(frozen=True)
class Suite:
    """A named env configuration and the seeds its episodes use."""

    name: str
    version: int
    index: int
    description: str
    overrides: dict = field(default_factory=dict)
    scenarios: tuple[str, ...] = ()
    """Preset scenarios cycled through episode by episode (the map is then fixed; the seed still seeds
    the env)."""

    @property
    def versioned_name(self) -> str:
        return f"{self.name}-v{self.version}"

    def seeds(self, episodes: int, offset: int = 0) -> list[int]:
        """The suite's first ``episodes`` seeds after ``offset``."""
        if not (offset >= 0 and episodes >= 0 and offset + episodes <= SEEDS_PER_SUITE):
            raise ValueError(f"episodes + seed offset must fit the suite's {SEEDS_PER_SUITE} seeds, "
                             f"got episodes={episodes}, offset={offset}")
        first = BENCHMARK_SEED_BASE + self.index * SEEDS_PER_SUITE + offset
        return list(range(first, first + episodes))

    def env_kwargs(self, episode: int) -> dict:
        """``gym.make`` keyword arguments for the suite's ``episode``-th episode."""
        kwargs = dict(self.overrides)
        if self.scenarios:
            kwargs["scenario"] = self.scenarios[episode % len(self.scenarios)]
        return kwargs


SUITES = {s.name: s for s in (
    Suite("clear", 1, 0, "no threats: the route alone (sanity: route-follow must succeed)",
          dict(num_static_threats=0, num_dynamic_threats=0)),
    Suite("static", 1, 1, "one sudden static threat on the route ahead",
          dict(num_static_threats=1, num_dynamic_threats=0)),
    Suite("dynamic", 1, 2, "one constant-velocity threat, head-on along the route (paper sec. 3.4), "
                           "left or right", dict(num_static_threats=0, num_dynamic_threats=1, dynamic_mode="along")),
    Suite("mixed", 1, 3, "one static and one moving threat (along or crossing)",
          dict(num_static_threats=1, num_dynamic_threats=1, dynamic_mode="mixed")),
    Suite("multi", 1, 4, "two static and two moving threats, triggers close together (beyond the paper)",
          dict(num_static_threats=2, num_dynamic_threats=2, dynamic_mode="mixed",
               trigger_progress_range=(0.15, 0.4))),
    Suite("paper", 1, 5, "the paper's presets (Figs. 23, 18): two fixed maps, a centred static threat, alone or "
                         "with a moving threat on the left or right; cycled episode by episode",
          scenarios=("paper-1", "paper-2", "paper-1-left", "paper-1-right", "paper-2-left", "paper-2-right")),
    Suite("crossing", 1, 6, "four moving threats crossing the route from the side at 30-150 degrees to it, "
                            "6-8 m/s, radius 3-5 m, triggers close together",
          dict(num_static_threats=0, num_dynamic_threats=4, dynamic_mode="crossing",
               crossing_angle_range=(math.radians(30), math.radians(150)), dynamic_speed_range=(6.0, 8.0),
               dynamic_lead_range=(11.0, 15.0), threat_radius_range=(3.0, 5.0), trigger_progress_range=(0.15, 0.4))),
    Suite("fast", 1, 7, "four moving threats faster than the UAV, 1.5-2x its cruise speed (12-16 m/s), along or "
                        "crossing, radius 3-4.5 m",
          dict(num_static_threats=0, num_dynamic_threats=4, dynamic_mode="mixed", dynamic_speed_range=(12.0, 16.0),
               dynamic_lead_range=(8.0, 13.0), threat_radius_range=(3.0, 4.5), trigger_progress_range=(0.15, 0.45))),
    Suite("dense", 1, 8, "ten threats over the route (five static, five moving along or crossing) and 25 known "
                         "obstacles",
          dict(num_obstacles=25, num_static_threats=5, num_dynamic_threats=5, dynamic_mode="mixed",
               trigger_progress_range=(0.1, 0.6))),
)}
DEFAULT_SUITES = ("static", "dynamic", "mixed", "multi", "paper", "crossing", "fast", "dense")


def get_suite(name: str) -> Suite:
    """A suite by base name; an unknown name raises ValueError listing the valid ones."""
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; valid: {', '.join(SUITES)}")
    return SUITES[name]
