"""`make demo` is the quick comparison: a few episodes per cell, the table, GIFs of the main policies only."""

from pathlib import Path

import pytest

from baselines.bench import demo


@pytest.fixture
def calls(monkeypatch):
    seen = {"benchmark": [], "gifs": []}
    monkeypatch.setattr(demo.benchmark, "run", lambda argv: seen["benchmark"].append(argv))

    class Summary:
        is_success, collision, steps = True, None, 1

        def __init__(self, path):
            self.path = path

    def record(env, policy, path, **kwargs):
        seen["gifs"].append(Path(path).stem)
        return Summary(path)

    monkeypatch.setattr(demo, "record_episode", record)
    monkeypatch.setattr(demo, "make_policy", lambda name, env, seed: name)
    return seen


def test_the_default_demo_is_small_and_records_the_main_policies(calls, tmp_path):
    demo.main(["--out", str(tmp_path)])
    (argv,) = calls["benchmark"]
    assert argv[argv.index("--episodes") + 1] == "3"
    policies = argv[argv.index("--policies") + 1].split(",")
    assert set(demo.POLICIES) <= set(policies) and any(p.startswith("sb3:") for p in policies)
    assert sorted(calls["gifs"]) == sorted(demo.MAIN_GIFS)


def test_all_gifs_records_every_policy(calls, tmp_path):
    demo.main(["--out", str(tmp_path), "--gifs", "all", "--episodes", "30"])
    assert len(calls["gifs"]) == len(demo.demo_policies()) > len(demo.MAIN_GIFS)


def test_bad_episodes_are_refused_before_any_work(calls, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        demo.main(["--out", str(tmp_path), "--episodes", "0"])
    assert exit_.value.code == 2 and "--episodes must be >= 1, got 0" in capsys.readouterr().err
    assert calls["benchmark"] == []


def test_help_shows_the_defaults(capsys):
    with pytest.raises(SystemExit):
        demo.main(["--help"])
    assert "(default: 3)" in capsys.readouterr().out
