"""Frozen benchmark suites: named, versioned env configurations, each with three disjoint seed splits.

Every suite has a ``train``, a ``validation`` and a ``test`` split (MetaDrive-style: apart by construction):

| split | seeds | use |
|---|---|---|
| ``train`` | [0, 1 000 000), shared by every suite | training, tuning, DAgger, anything that picks parameters |
| ``validation`` | the first half of the suite's block: block + [0, 50 000) | development checks, ablations, notes |
| ``test`` | the second half: block + [50 000, 100 000) | the published tables, and nothing else |

A suite's block is [2 000 000 + 100 000 × index, + 100 000). [1 000 000, 1 100 000) stays the EvalCallback's
evaluation seeds during training (``EVAL_SEEDS``, a validation use). The validation half holds every seed the
benchmark ran before splits existed (0.4 and earlier published offsets 0-99 of each block, and later checks
a few thousand further): those episodes were seen during development, so they are validation episodes.
``Suite.seeds`` defaults to ``validation``; only the benchmark asks for ``test`` (``--split``, default test).

A suite's name carries its version (``static-v1``); a definition that changes gets a new version and the old
one stays available (``SUITE_VERSIONS``; ``tests/test_suites.py`` pins every version's ``fingerprint``). A
base name (``static``) means its newest version. ``paper-v1`` cycles six fixed presets and ignores the seed:
it has six distinct episodes however many are run (``distinct_episodes``); ``paper-v2`` draws the paper's
setting per seed. ``dense-v1`` was made harder (four + four threats to five + five) after its first numbers
were seen, under the same name; ``dense-v2`` is that definition under a name that has only ever meant it.

``crossing``, ``fast`` and ``dense`` exist to separate planners: each was tuned as hard as two checks allow,
route-follow failing at least 95 % of its episodes and the feasibility oracle (``python -m baselines.bench.oracle``,
then the one now named ``oracle-foresight``, which knows the threats still to appear) finding a flight in at least
95 %, on training and the then benchmark (now validation) seeds.

``windy``, ``noisy`` and ``late`` are ``multi``'s threats with wind, with sensing errors, and with late, narrow
sensing (``uav_threat_env.wind``, ``uav_threat_env.sensing``; ``docs/disturbances.md``), tuned on training and
validation seeds only: route-follow fails all of 100 validation episodes of each, and the oracles (which see the
truth, so they check the scenes, not the sensing) find a flight in 97-100 % (foresight) and 85-100 % (causal) of 40.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field

TRAIN_SEEDS = range(0, 1_000_000)
EVAL_SEEDS = range(1_000_000, 1_100_000)
BENCHMARK_SEED_BASE = 2_000_000
SEEDS_PER_SUITE = 100_000
#: The seed splits, in the order of ``--split``'s help.
SPLITS = ("train", "validation", "test")
#: Offsets in a suite's block of its validation and test splits.
VALIDATION_OFFSETS = range(0, 50_000)
TEST_OFFSETS = range(50_000, SEEDS_PER_SUITE)


def check_split(split: str) -> str:
    """``split`` if it is one of ``SPLITS``; ValueError naming it and the valid ones otherwise."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid: {', '.join(SPLITS)}")
    return split


@dataclass(frozen=True)
class Suite:
    """A named env configuration and the seeds its episodes use, per split."""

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

    @property
    def distinct_episodes(self) -> int | None:
        """How many different episodes the suite has: the number of presets when its presets ignore the seed
        (``paper-v1``: 6), None when every seed draws its own."""
        return len(self.scenarios) or None

    def block(self, split: str = "validation") -> range:
        """All seeds of ``split`` (one of ``SPLITS``)."""
        if check_split(split) == "train":
            return TRAIN_SEEDS
        first = BENCHMARK_SEED_BASE + self.index * SEEDS_PER_SUITE
        offsets = TEST_OFFSETS if split == "test" else VALIDATION_OFFSETS
        return range(first + offsets.start, first + offsets.stop)

    def seeds(self, episodes: int, offset: int = 0, split: str = "validation") -> list[int]:
        """The first ``episodes`` seeds after ``offset`` of ``split`` (default validation: development's; the
        published tables come from ``test``)."""
        block = self.block(split)
        if not (offset >= 0 and episodes >= 0 and offset + episodes <= len(block)):
            raise ValueError(f"episodes + seed offset must fit the {len(block)} seeds of the suite's {split} split, "
                             f"got episodes={episodes}, offset={offset}")
        return list(block[offset : offset + episodes])

    def split_of(self, seed: int) -> str | None:
        """The split ``seed`` belongs to (``train`` first: its seeds are shared by every suite), None if none."""
        return next((split for split in SPLITS if seed in self.block(split)), None)

    def env_kwargs(self, episode: int) -> dict:
        """``gym.make`` keyword arguments for the suite's ``episode``-th episode."""
        kwargs = dict(self.overrides)
        if self.scenarios:
            kwargs["scenario"] = self.scenarios[episode % len(self.scenarios)]
        return kwargs

    def fingerprint(self) -> str:
        """A digest of the definition (name, version, seed block, overrides, presets, split layout): a change
        to any of them changes it, which ``tests/test_suites.py`` refuses without a new version."""
        text = json.dumps({"name": self.name, "version": self.version, "index": self.index,
                           "overrides": self.overrides, "scenarios": list(self.scenarios),
                           "splits": {s: [self.block(s).start, self.block(s).stop] for s in SPLITS}},
                          sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


_CROSSING = dict(num_static_threats=0, num_dynamic_threats=4, dynamic_mode="crossing",
                 crossing_angle_range=(math.radians(30), math.radians(150)), dynamic_speed_range=(6.0, 8.0),
                 dynamic_lead_range=(11.0, 15.0), threat_radius_range=(3.0, 5.0), trigger_progress_range=(0.15, 0.4))
_DENSE = dict(num_obstacles=25, num_static_threats=5, num_dynamic_threats=5, dynamic_mode="mixed",
              trigger_progress_range=(0.1, 0.6))
_DENSE_TEXT = "ten threats over the route (five static, five moving along or crossing) and 25 known obstacles"

#: The threats of multi-v1, the clean reference of the disturbed suites below.
_MULTI = dict(num_static_threats=2, num_dynamic_threats=2, dynamic_mode="mixed", trigger_progress_range=(0.15, 0.4))
_WINDY = dict(wind_speed=2.0, wind_direction=math.pi / 2, gust_intensity=1.0, gust_time_constant=2.0)
_NOISY = dict(threat_position_noise=1.0, threat_velocity_noise=1.0, missed_detection_probability=0.2,
              position_noise=0.5, heading_noise=0.05)
_LATE = dict(detection_latency=0.75, sensor_range=30.0, sensor_fov=math.pi / 4, dynamic_lead_range=(12.0, 16.5))

#: Disturbances a training run can randomise over (``train.config``'s ``disturbances``), at the levels of the
#: disturbed suites: windy-v1's wind, noisy-v1's sensing errors, late-v1's latency and field of view. late-v1's
#: shorter range is left out: it changes the observation's scale, so its models would not share one input.
DISTURBANCES = {"none": {}, "wind": _WINDY, "noise": _NOISY,
                "latency": dict(detection_latency=_LATE["detection_latency"], sensor_fov=_LATE["sensor_fov"])}

#: Every suite version ever defined, by versioned name (``static-v1``); old versions stay runnable.
SUITE_VERSIONS = {s.versioned_name: s for s in (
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
                         "with a moving threat on the left or right; cycled episode by episode. The seed changes "
                         "nothing: six distinct episodes",
          scenarios=("paper-1", "paper-2", "paper-1-left", "paper-1-right", "paper-2-left", "paper-2-right")),
    Suite("paper", 2, 5, "the paper's setting drawn per seed (Figs. 17-18): a map of the paper's kind (8 round "
                         "obstacles of radius 4-6.5 m, start and target at least 100 m apart), a static threat "
                         "centred on the route 16-24 m past its trigger (at 25-45 % of the route) and a moving "
                         "threat head-on along the route at 3-5 m/s, offset left or right (less than the radius "
                         "sum), radius 2-3.5 m",
          dict(num_obstacles=8, obstacle_radius_range=(4.0, 6.5), start_goal_min_distance=100.0,
               num_static_threats=1, num_dynamic_threats=1, dynamic_mode="along", static_lateral_fraction=0.0,
               trigger_progress_range=(0.25, 0.45), static_ahead_range=(16.0, 24.0), dynamic_speed_range=(3.0, 5.0),
               dynamic_lead_range=(14.0, 22.0), threat_radius_range=(2.0, 3.5))),
    Suite("crossing", 1, 6, "four moving threats crossing the route from the side at 30-150 degrees to it, "
                            "6-8 m/s, radius 3-5 m, triggers close together", _CROSSING),
    Suite("fast", 1, 7, "four moving threats faster than the UAV, 1.5-2x its cruise speed (12-16 m/s), along or "
                        "crossing, radius 3-4.5 m",
          dict(num_static_threats=0, num_dynamic_threats=4, dynamic_mode="mixed", dynamic_speed_range=(12.0, 16.0),
               dynamic_lead_range=(8.0, 13.0), threat_radius_range=(3.0, 4.5), trigger_progress_range=(0.15, 0.45))),
    Suite("dense", 1, 8, _DENSE_TEXT + " (before commit 8f248bc: eight threats, four and four, under this name)",
          _DENSE),
    Suite("dense", 2, 8, _DENSE_TEXT, _DENSE),
    Suite("windy", 1, 9, "multi-v1's four threats in wind: a steady 2 m/s wind toward +y plus Ornstein-Uhlenbeck gusts "
                         "(1 m/s per component, 2 s correlation time) pushing the UAV (uav_threat_env.wind)",
          {**_MULTI, **_WINDY}),
    Suite("noisy", 1, 10, "multi-v1's four threats sensed with errors: threat positions 1 m and velocities 1 m/s "
                          "(standard deviations, per step), 20 % of detections missed per step, own position 0.5 m "
                          "and heading 0.05 rad (uav_threat_env.sensing)",
          {**_MULTI, **_NOISY}),
    Suite("late", 1, 11, "multi-v1's four threats sensed late and narrowly: detected 0.75 s after they appear, within "
                         "30 m and 45 degrees either side of the heading (uav_threat_env.sensing); moving threats "
                         "meet the route 12-16.5 m past their trigger, inside the shorter range",
          {**_MULTI, **_LATE}),
)}
#: The newest version of each suite, by base name (what ``--suites static`` means).
SUITES = {s.name: s for s in sorted(SUITE_VERSIONS.values(), key=lambda s: (s.index, s.version))}
DEFAULT_SUITES = ("static", "dynamic", "mixed", "multi", "paper", "crossing", "fast", "dense")


def get_suite(name: str) -> Suite:
    """A suite by base name (its newest version) or versioned name (``paper-v1``); an unknown name raises
    ValueError listing the valid ones."""
    if name in SUITES:
        return SUITES[name]
    if name in SUITE_VERSIONS:
        return SUITE_VERSIONS[name]
    raise ValueError(f"unknown suite {name!r}; valid: {', '.join(SUITES)} (newest versions) or "
                     f"{', '.join(SUITE_VERSIONS)}")
