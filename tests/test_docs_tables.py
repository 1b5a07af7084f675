"""docs/gen_tables.py: the README's and the docs' generated blocks equal what the committed result files give
(so no number in them is typed by hand), the results agree with their episodes, and the tables and figures
hold every policy of the frame in the frame's order of mean success."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from baselines.bench.benchmark import wilson_interval

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("gen_tables", ROOT / "docs" / "gen_tables.py")
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)


@pytest.fixture(scope="module")
def committed():
    return gen.load_results(), gen.load_episodes()


def frame(rates: dict[str, dict[str, float]], n: int = 100) -> list[dict]:
    """A results frame with the given success rates (policy -> suite -> rate), Wilson intervals, the rest
    of the episodes split into threat hits and time-outs."""
    rows = []
    for policy, suites in rates.items():
        for suite, rate in suites.items():
            lo, hi = wilson_interval(round(rate * n), n)
            rows.append({"policy": policy, "suite": suite, "episodes": n, "complete": True, "success_rate": rate,
                         "success_ci_low": lo, "success_ci_high": hi, "collision_rate": (1 - rate) / 2,
                         "threat_collision_rate": (1 - rate) / 2, "obstacle_boundary_collision_rate": 0.0,
                         "timeout_rate": (1 - rate) / 2, "mean_min_clearance": 1.0, "p5_min_clearance": 0.5,
                         "mean_path_length_ratio": 1.0, "mean_curvature_sq": 0.2, "decision_ms_p50": 0.1,
                         "decision_ms_p99": 2.0})
    return rows


def test_committed_blocks_equal_the_generator_output(committed, monkeypatch, tmp_path, capsys):
    results, episodes = committed
    rendered = gen.render(results, episodes)
    assert set(rendered) == {ROOT / "README.md", ROOT / "docs" / "leaderboard.md", ROOT / "docs" / "performance.md",
                             ROOT / "docs" / "seed_stats.md", ROOT / "docs" / "disturbances.md"}
    for path, text in rendered.items():
        assert path.read_text(encoding="utf-8") == text, f"{path.name} is out of date: run python docs/gen_tables.py"
    # --check on these blocks (rendered once: the bootstraps take most of the time), then on a stale copy
    monkeypatch.setattr(gen, "load_results", lambda: results)
    monkeypatch.setattr(gen, "load_episodes", lambda: episodes)
    monkeypatch.setattr(gen, "render", lambda *_: rendered)
    assert gen.main(["--check"]) == 0
    stale = tmp_path / "README.md"
    stale.write_text("an old README\n", encoding="utf-8")
    monkeypatch.setattr(gen, "ROOT", tmp_path)
    monkeypatch.setattr(gen, "render", lambda *_: {stale: rendered[ROOT / "README.md"]})
    assert gen.main(["--check"]) == 1
    assert "out of date: README.md" in capsys.readouterr().err
    assert stale.read_text(encoding="utf-8") == "an old README\n"  # --check changes nothing


def test_agents_block_pools_each_configurations_seeds_on_the_test_split():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("<!-- BEGIN test-agents")[1].split("<!-- END test-agents -->")[0]
    rows = {line.split("`")[1]: line.split(" | ")[1] for line in block.splitlines() if line.startswith("| `")}
    assert rows == {name: str(len(specs)) for name, specs in gen.AGENT_CONFIGS.items()}  # the seeds column
    assert "**test** split" in block and "two-level bootstrap" in block
    for name, planner in gen.AGENT_PAIRS:  # a verdict line per pair, naming every training seed
        (line,) = [line for line in block.splitlines() if line.startswith(f"* `{name}` vs `{planner}`")]
        assert all(f"seed {seed} " in line for seed in range(len(gen.AGENT_CONFIGS[name])))


@pytest.mark.parametrize("name, configs, pairs, paired_seeds", [
    ("test-dr", "DR_CONFIGS", "DR_PAIRS", "its seed of the same number"),
    ("test-disturbed-agents", "AGENT_CONFIGS", "AGENT_PAIRS", "the planner"),
])
def test_disturbed_agent_blocks_pool_every_seed_on_the_four_suites(name, configs, pairs, paired_seeds):
    configs, pairs = getattr(gen, configs), getattr(gen, pairs)
    text = (ROOT / "docs" / "disturbances.md").read_text(encoding="utf-8")
    block = text.split(f"<!-- BEGIN {name} ")[1].split(f"<!-- END {name} -->")[0]
    rows = {line.split("`")[1]: line.split(" | ")[1] for line in block.splitlines() if line.startswith("| `")}
    assert rows == {config: str(len(specs)) for config, specs in configs.items()}  # the seeds column
    (header,) = [line for line in block.splitlines() if line.startswith("| configuration")]
    assert header.split(" | ")[2:6] == ["multi", "windy", "noisy", "late"]
    for config, other in pairs:
        (line,) = [line for line in block.splitlines() if line.startswith(f"* `{config}` vs `{other}`")]
        assert all(f"seed {seed} " in line for seed in range(len(configs[config])))
    assert paired_seeds in block


@pytest.mark.parametrize("make, suites, pooled", [
    ("test_frame", ("static", "dynamic", "mixed", "multi", "paper", "crossing", "fast", "dense"),
     {"ppo_candidate_multi (5 seeds)", "ppo_dagger_finetune (5 seeds)"}),
    ("disturbed_frame", ("multi", "windy", "noisy", "late"),
     {"ppo_candidate_multi (5 seeds)", "ppo_candidate_multi_dr (5 seeds)", "ppo_dagger_finetune (5 seeds)"}),
])
def test_test_split_figures_hold_every_policy_on_every_suite(make, suites, pooled):
    rows = getattr(gen, make)()
    policies, ordered, by = gen._grid(rows)  # raises on a missing cell
    assert [s.rsplit("-", 1)[0] for s in ordered] == list(suites)
    assert pooled <= set(policies) and {"paper-multi", "dwa", "vo"} <= set(policies)
    for row in by.values():
        assert row["success_ci_low"] <= row["success_rate"] <= row["success_ci_high"]
    fig = gen.leaderboard_figure(rows, gen.TEST_FIGURE_TITLE)
    assert fig.axes[0].get_title().startswith("test split")
    gen.save(fig, Path("/dev/null"))


def test_validation_leaderboard_is_every_policy_by_every_suite(committed):
    results, _ = committed
    page = (ROOT / "docs" / "leaderboard.md").read_text(encoding="utf-8")
    block = page.split("<!-- BEGIN leaderboard")[1].split("<!-- END leaderboard -->")[0]
    policies = {gen.label(r["policy"]) for r in results}
    suites = {r["suite"] for r in results}
    assert len(policies) == 15 and len(suites) == 8 and len(results) == 15 * 8
    rows = [line for line in block.splitlines() if line.startswith("| `")]
    assert {row.split("`")[1] for row in rows} == policies
    assert all(row.count(" [") == len(suites) for row in rows)


def test_results_files_agree_with_their_episodes(committed):
    """Each results.csv row is what its episodes give: outcome shares, Wilson interval, clearance."""
    results, episodes = committed
    cells: dict = {}
    for e in episodes:
        cells.setdefault((e["policy"], e["suite"]), []).append(e)
    assert list(cells) == [(r["policy"], r["suite"]) for r in results]
    for r in results:
        group = cells[r["policy"], r["suite"]]
        n = len(group)
        successes = sum(e["outcome"] == "success" for e in group)
        ci = stats.binomtest(successes, n).proportion_ci(0.95, method="wilson")
        clearance = [e["min_clearance"] for e in group]
        expected = {"success_rate": successes / n, "success_ci_low": ci.low, "success_ci_high": ci.high,
                    "threat_collision_rate": sum(e["collision"] == "threat" for e in group) / n,
                    "obstacle_boundary_collision_rate": sum(e["collision"] in ("obstacle", "boundary")
                                                            for e in group) / n,
                    "timeout_rate": sum(e["outcome"] == "timeout" for e in group) / n,
                    "mean_min_clearance": float(np.mean(clearance)),
                    "p5_min_clearance": float(np.percentile(clearance, 5))}
        assert r["episodes"] == n == 100 and r["complete"]
        for key, value in expected.items():  # results.csv keeps 6 significant digits
            assert math.isclose(r[key], value, rel_tol=1e-5, abs_tol=1e-6), (r["policy"], r["suite"], key)


def test_with_intervals_replaces_the_interval_columns_only():
    rows = frame({"a": {"s1-v1": 0.2}})
    exact = gen.with_intervals(rows, lambda k, n: tuple(stats.binomtest(k, n).proportion_ci(0.95)))
    assert exact[0]["success_ci_low"] == pytest.approx(0.1267, abs=1e-4)  # Clopper-Pearson of 20 / 100
    assert exact[0]["success_ci_high"] == pytest.approx(0.2918, abs=1e-4)
    assert {k: v for k, v in exact[0].items() if not k.startswith("success_ci")} == \
        {k: v for k, v in rows[0].items() if not k.startswith("success_ci")}
    assert "[exact interval]" in gen.leaderboard_markdown(exact, interval_name="exact interval")


def test_leaderboard_sorts_by_mean_success_and_prints_the_frames_intervals():
    rows = frame({"a": {"s1-v1": 0.2, "s2-v1": 0.4}, "sb3:models/b.zip": {"s1-v1": 0.9, "s2-v1": 0.5},
                  "c": {"s1-v1": 0.3, "s2-v1": 0.3}})
    rows[0]["success_ci_low"], rows[0]["success_ci_high"] = 0.01, 0.77  # another interval: shown as given
    table = gen.leaderboard_markdown(rows).splitlines()
    assert table[0] == "| policy | s1 | s2 | mean |"
    assert [line.split("`")[1] for line in table[2:5]] == ["b", "a", "c"]
    assert table[3].startswith("| `a` | 0.20 [0.01, 0.77] | 0.40 [")
    assert table[2].endswith("| 0.70 |")


def test_leaderboard_refuses_a_frame_with_a_missing_cell():
    rows = frame({"a": {"s1-v1": 0.2, "s2-v1": 0.4}, "b": {"s1-v1": 0.9}})
    with pytest.raises(ValueError, match=r"no row for \[\('b', 's2-v1'\)\]"):
        gen.leaderboard_markdown(rows)


def test_figures_show_every_policy_in_leaderboard_order():
    rows = frame({"a": {"s1-v1": 0.2, "s2-v1": 0.4}, "b": {"s1-v1": 0.9, "s2-v1": 0.5}})
    fig = gen.leaderboard_figure(rows)
    heat, bars = fig.axes[0], fig.axes[1]
    assert [t.get_text() for t in heat.get_yticklabels()] == ["b", "a"]
    assert "0.90\n[0.83, 0.94]" in [t.get_text() for t in heat.texts]
    assert len(bars.patches) == 2 * 4  # success, threat, obstacle/edge, time-out per policy
    gen.save(fig, Path("/dev/null"))
    episodes = [{"policy": p, "decision_ms_p50": 0.1 * (i + 1), "decision_ms_p99": 1.0} for i, p in
                enumerate(["a", "b", "a"])]
    fig = gen.decision_time_figure(episodes, rows)
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["b", "a"]
    assert fig.axes[0].get_xscale() == "log"
    gen.save(fig, Path("/dev/null"))
    with pytest.raises(ValueError, match=r"no episodes for \['b'\]"):
        gen.decision_time_figure([e for e in episodes if e["policy"] == "a"], rows)


def test_replace_block_needs_exactly_one_marker_pair():
    text = "x\n<!-- BEGIN t (generated) -->\nold\n<!-- END t -->\ny\n"
    assert gen.replace_block(text, "t", "new\n") == "x\n<!-- BEGIN t (generated) -->\nnew\n<!-- END t -->\ny\n"
    with pytest.raises(ValueError, match="found 0"):
        gen.replace_block(text, "u", "new")
    with pytest.raises(ValueError, match="found 2"):
        gen.replace_block(text + text, "t", "new")


def test_demo_time_counts_the_first_episodes_of_each_cell():
    episodes = [{"policy": p, "suite": s, "episode": e, "episode_s": 1.0} for p in "ab" for s in "xy"
                for e in range(40)]
    text = gen.demo_time_markdown(episodes, per_cell=30, workers=2)
    assert text.startswith("its 120 episodes took 1.0 min on 2 workers")
    from baselines.bench.demo import EPISODES

    default = gen.demo_time_markdown(episodes, workers=2)  # make demo's own episodes per cell
    assert default.startswith(f"its {4 * EPISODES} episodes took {4 * EPISODES / 2 / 60:.1f} min")
