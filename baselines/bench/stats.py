"""The benchmark's statistics: intervals that mean what they say and paired tests on the episodes policies share.

* one policy on one suite: an exact (Clopper-Pearson) 95 % interval of its success rate, or Wilson's
  (``success_interval``); a suite whose presets ignore the seed (``paper-v1``) counts its distinct episodes;
* several training seeds of one configuration: a two-level bootstrap, resampling seeds and then episodes
  (``two_level_bootstrap``; every seed flies the same episodes, so with ``shared_episodes`` one draw of
  episodes serves every seed), never narrower than the exact interval of the distinct episodes at the
  pooled rate; the interquartile mean (``iqm``) for aggregates, as rliable (Agarwal et al. 2021);
* two policies on the same episodes: the exact McNemar test (``mcnemar``: a two-sided binomial test on the
  episodes only one of them succeeds in) for success, a paired bootstrap (``paired_bootstrap``) for a
  continuous metric on the episodes both succeed in; Holm's correction across suites (``holm``), and
  ``compare`` turning them into "A beats B", "B beats A" or "tie" at ``ALPHA``.

``scipy.stats`` does the binomial tests and intervals; the bootstraps are written here because scipy's
``bootstrap`` has no two-level resampling, and rliable (which has a stratified one) pulls in ``arch``, which
does not import with this project's pandas. Bootstraps are seeded: the same input gives the same interval.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: Significance level of every test and the complement of every interval's coverage.
ALPHA = 0.05
#: Bootstrap resamples, and the seed of their generator.
RESAMPLES = 9999
RANDOM_SEED = 0
#: ``success_interval`` methods.
INTERVAL_METHODS = ("exact", "wilson")
#: The three answers of ``compare``.
VERDICTS = ("A beats B", "B beats A", "tie")


def success_interval(successes: int, n: int, method: str = "exact", alpha: float = ALPHA) -> tuple[float, float]:
    """(low, high) of a ``1 - alpha`` interval of a success rate, ``successes`` of ``n``: ``exact``
    (Clopper-Pearson: exact coverage, the low end 0 only at 0 successes and the high end 1 only at n) or
    ``wilson``. ValueError for a count outside [0, n] or an unknown method."""
    if method not in INTERVAL_METHODS:
        raise ValueError(f"unknown interval method {method!r}; valid: {', '.join(INTERVAL_METHODS)}")
    if not (isinstance(n, (int, np.integer)) and n >= 1 and 0 <= successes <= n):
        raise ValueError(f"successes must be in [0, n] with n >= 1, got {successes} of {n}")
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(1 - alpha, method=method)
    return float(ci.low), float(ci.high)


def iqm(values) -> float:
    """Interquartile mean: the mean of the middle 50 % (``scipy.stats.trim_mean`` cutting 25 % each end)."""
    return float(stats.trim_mean(np.ravel(np.asarray(values, dtype=float)), 0.25))


def _percentile_interval(samples: np.ndarray, alpha: float) -> tuple[float, float]:
    low, high = np.quantile(samples, [alpha / 2, 1 - alpha / 2])
    return float(low), float(high)


def two_level_bootstrap(per_seed: Sequence[Sequence[float]], statistic: Callable = np.mean,
                        shared_episodes: bool = False, resamples: int = RESAMPLES, alpha: float = ALPHA,
                        seed: int = RANDOM_SEED) -> tuple[float, float, float]:
    """(point, low, high): ``statistic`` of the per-seed means and its ``1 - alpha`` percentile interval when
    training seeds are resampled with replacement, then each drawn seed's episodes. ``per_seed[i]`` holds seed
    i's per-episode values (1/0 for success). With ``shared_episodes`` every seed flew the same episodes in the
    same order (equal lengths): one draw of episode indices per resample serves every seed, so an episode hard
    for all seeds is drawn or left out for all of them; else each drawn seed gets its own draw."""
    arrays = [np.asarray(values, dtype=float) for values in per_seed]
    if not arrays or any(len(a) == 0 for a in arrays):
        raise ValueError("two_level_bootstrap needs at least one seed and an episode per seed")
    lengths = np.array([len(a) for a in arrays])
    if shared_episodes and len(set(lengths.tolist())) != 1:
        raise ValueError(f"shared_episodes needs every seed to have the same episodes, got lengths {lengths.tolist()}")
    means = np.array([a.mean() for a in arrays])
    point = float(statistic(means))
    padded = np.zeros((len(arrays), lengths.max()))
    for i, a in enumerate(arrays):
        padded[i, : len(a)] = a
    rng = np.random.default_rng(seed)
    out = np.empty(resamples)
    n_seeds, width = len(arrays), int(lengths.max())
    chunk = max(1, 2_000_000 // max(1, n_seeds * width))
    for start in range(0, resamples, chunk):
        b = min(chunk, resamples - start)
        seeds = rng.integers(n_seeds, size=(b, n_seeds))  # (B, S) drawn seeds
        n = lengths[seeds][..., None]  # (B, S, 1) episodes of each drawn seed
        if shared_episodes:
            episodes = np.broadcast_to(rng.integers(width, size=(b, 1, width)), (b, n_seeds, width))
        else:
            episodes = (rng.random((b, n_seeds, width)) * n).astype(np.int64)
        valid = np.arange(width)[None, None, :] < n
        drawn = padded[seeds[..., None], episodes]
        seed_means = np.where(valid, drawn, 0.0).sum(axis=2) / n[..., 0]
        out[start : start + b] = np.apply_along_axis(statistic, 1, seed_means) if statistic is not np.mean \
            else seed_means.mean(axis=1)
    low, high = _percentile_interval(out, alpha)
    return point, min(low, point), max(high, point)


def seeds_success_interval(per_seed: Sequence[Sequence[bool]], distinct_episodes: int | None = None,
                           shared_episodes: bool = True, alpha: float = ALPHA) -> tuple[float, float, float]:
    """(mean success, low, high) of a configuration flown by several training seeds on one suite: the two-level
    bootstrap, widened to the exact interval of ``distinct_episodes`` (default: one seed's episodes) at the pooled
    rate, since the seeds share their episodes and a bootstrap of all-successes has no spread."""
    point, low, high = two_level_bootstrap(per_seed, shared_episodes=shared_episodes, alpha=alpha)
    n = distinct_episodes or max(len(s) for s in per_seed)
    exact_low, exact_high = success_interval(round(point * n), n, "exact", alpha)
    return point, min(low, exact_low), max(high, exact_high)


@dataclass(frozen=True)
class McNemar:
    """The exact McNemar test of paired successes: episodes only A succeeded in, only B, and the two-sided p."""

    a_only: int
    b_only: int
    p: float


def mcnemar(a_success: Sequence[bool], b_success: Sequence[bool]) -> McNemar:
    """Exact McNemar test on paired outcomes (the same episodes, in the same order): a two-sided binomial test
    (``scipy.stats.binomtest``, p = 1/2) of the discordant pairs; p = 1 when there are none."""
    a, b = np.asarray(a_success, dtype=bool), np.asarray(b_success, dtype=bool)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired outcomes need two equal-length 1-D sequences, got shapes {a.shape} and {b.shape}")
    a_only, b_only = int(np.sum(a & ~b)), int(np.sum(b & ~a))
    p = 1.0 if a_only + b_only == 0 else float(stats.binomtest(a_only, a_only + b_only, 0.5).pvalue)
    return McNemar(a_only, b_only, p)


@dataclass(frozen=True)
class PairedDifference:
    """A paired bootstrap of ``statistic(a - b)``: its value, ``1 - alpha`` interval and two-sided p."""

    n: int
    difference: float
    low: float
    high: float
    p: float


def paired_bootstrap(a: Sequence[float], b: Sequence[float], statistic: Callable = np.median,
                     resamples: int = RESAMPLES, alpha: float = ALPHA, seed: int = RANDOM_SEED) -> PairedDifference:
    """``statistic`` of the per-episode differences ``a - b`` (the same episodes, in the same order) with a
    percentile interval from resampling episodes; p is twice the smaller share of resamples on either side of
    0 (at least 1 / (resamples + 1)), 1 when every difference is 0."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or len(a) == 0:
        raise ValueError(f"paired values need two equal-length non-empty 1-D sequences, got {a.shape} and {b.shape}")
    d = a - b
    value = float(statistic(d))
    if np.all(d == 0):
        return PairedDifference(len(d), value, value, value, 1.0)
    rng = np.random.default_rng(seed)
    samples = np.asarray(statistic(d[rng.integers(len(d), size=(resamples, len(d)))], axis=1), dtype=float)
    low, high = _percentile_interval(samples, alpha)
    side = min(np.mean(samples <= 0), np.mean(samples >= 0))
    p = float(min(1.0, max(2 * side, 1 / (resamples + 1))))
    return PairedDifference(len(d), value, low, high, p)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (step-down, monotone, capped at 1), in the input's order."""
    p = np.asarray(pvalues, dtype=float)
    order = np.argsort(p, kind="stable")
    m = len(p)
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted.tolist()


# --- comparisons on benchmark episode rows ----------------------------------------------------------
#: Continuous metrics ``compare`` can test, and whether lower is better for each.
LOWER_IS_BETTER = {"curvature_sq": True, "path_length_ratio": True, "max_curvature": True, "rms_jerk": True,
                   "route_deviation": True, "min_clearance": False, "return": False, "episode_cost": True}
#: What ``compare`` tests: success (McNemar) or one of ``LOWER_IS_BETTER`` (paired bootstrap of the median
#: difference on the episodes both succeed in).
METRICS = ("success", *LOWER_IS_BETTER)


def _succeeded(row: dict) -> bool:
    return row["outcome"] == "success"


def paired_episodes(a: str, b: str, episodes: Sequence[dict]) -> dict[str, list[tuple[dict, dict]]]:
    """Per suite (first-appearance order), the (A row, B row) pairs of the episodes both policies flew, matched
    on (suite, seed, episode)."""
    index: dict[tuple, dict] = {}
    for row in episodes:
        if row["policy"] in (a, b):
            index[row["policy"], row["suite"], int(row["seed"]), int(row["episode"])] = row
    out: dict[str, list[tuple[dict, dict]]] = {}
    for (policy, suite, seed, episode), row in index.items():
        if policy == a and (b, suite, seed, episode) in index:
            out.setdefault(suite, []).append((row, index[b, suite, seed, episode]))
    return out


@dataclass(frozen=True)
class SuiteVerdict:
    """One suite of a comparison: the test's numbers, the Holm-adjusted p, and the verdict in the policies' names."""

    suite: str
    pairs: int
    a_value: float
    """A's success rate, or the median of the metric over the episodes both succeeded in."""
    b_value: float
    a_only: int
    """Success: episodes only A succeeded in. A metric: episodes where A was better."""
    b_only: int
    p: float
    p_holm: float
    verdict: str
    """``VERDICTS``' wording with the policies' names: "A beats B", "B beats A" or "tie"."""


@dataclass(frozen=True)
class Comparison:
    """``compare``'s answer: per suite, and overall (A beats B if it wins some suite and loses none)."""

    a: str
    b: str
    metric: str
    suites: tuple[SuiteVerdict, ...]
    verdict: str


def _words(verdict: str, a: str, b: str) -> str:
    return {"A beats B": f"{a} beats {b}", "B beats A": f"{b} beats {a}"}.get(verdict, "tie")


def compare(a: str, b: str, episodes: Sequence[dict], metric: str = "success", alpha: float = ALPHA) -> Comparison:
    """Policy ``a`` against ``b`` on the episodes both flew (benchmark ``episodes.csv`` rows, as dicts): per
    suite the exact McNemar test (``metric`` success) or a paired bootstrap of the median difference on the
    episodes both succeed in (a ``LOWER_IS_BETTER`` metric), Holm-adjusted across the suites; a suite's verdict is
    "A beats B" / "B beats A" when the adjusted p is below ``alpha``, else "tie" (in the policies' names). The
    overall verdict: one beats the other if it wins at least one suite and loses none, else "tie".
    ValueError for an unknown metric or no shared episodes."""
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; valid: {', '.join(METRICS)}")
    pairs = paired_episodes(a, b, episodes)
    if not pairs:
        raise ValueError(f"policies {a!r} and {b!r} share no episodes (same suite, seed and episode)")
    raw = []
    for suite, rows in pairs.items():
        if metric == "success":
            sa = [_succeeded(x) for x, _ in rows]
            sb = [_succeeded(y) for _, y in rows]
            test = mcnemar(sa, sb)
            raw.append((suite, len(rows), float(np.mean(sa)), float(np.mean(sb)), test.a_only, test.b_only, test.p,
                        test.a_only - test.b_only))
            continue
        both = [(float(x[metric]), float(y[metric])) for x, y in rows if _succeeded(x) and _succeeded(y)]
        if not both:
            raw.append((suite, 0, math.nan, math.nan, 0, 0, 1.0, 0.0))
            continue
        va, vb = np.array(both).T
        sign = -1.0 if LOWER_IS_BETTER[metric] else 1.0
        test = paired_bootstrap(va, vb)
        better = sign * (va - vb)
        raw.append((suite, len(both), float(np.median(va)), float(np.median(vb)), int(np.sum(better > 0)),
                    int(np.sum(better < 0)), test.p, sign * test.difference))
    adjusted = holm([r[6] for r in raw])
    verdicts = []
    for (suite, n, va, vb, a_only, b_only, p, direction), p_holm in zip(raw, adjusted):
        verdict = "tie" if p_holm >= alpha or direction == 0 else "A beats B" if direction > 0 else "B beats A"
        verdicts.append(SuiteVerdict(suite, n, va, vb, a_only, b_only, p, p_holm, _words(verdict, a, b)))
    wins_a = any(v.verdict == f"{a} beats {b}" for v in verdicts)
    wins_b = any(v.verdict == f"{b} beats {a}" for v in verdicts)
    overall = "A beats B" if wins_a and not wins_b else "B beats A" if wins_b and not wins_a else "tie"
    return Comparison(a, b, metric, tuple(verdicts), _words(overall, a, b))
