"""The benchmark's workers, output folder and interruption: nothing started that cannot help, nothing
written half, nothing finished lost."""

import csv
import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from baselines.bench import benchmark, journal
from baselines.bench.suites import get_suite

ROOT = Path(__file__).resolve().parent.parent


def _read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def _no_episode(*args, **kwargs):
    raise AssertionError("an episode ran before the input was checked")


@pytest.mark.parametrize("make_out, fragment", [
    (lambda tmp: tmp / "file.txt", "exists and is not a folder"),
    (lambda tmp: tmp / "file.txt" / "bench", "cannot be written"),
    (lambda tmp: Path("/proc/x/bench"), "cannot be written"),
    (lambda tmp: Path("/proc"), "cannot be written"),  # a folder that exists, where no file can be created
])
def test_unwritable_out_exits_2_before_any_episode(make_out, fragment, tmp_path, monkeypatch, capsys):
    (tmp_path / "file.txt").write_text("keep me")
    monkeypatch.setattr(benchmark, "run_episode", _no_episode)
    out = make_out(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "1", "--workers", "1",
                       "--no-progress", "--out", str(out)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert fragment in err and str(out) in err
    assert (tmp_path / "file.txt").read_text() == "keep me"


def test_workers_are_capped_at_the_cpus_with_a_warning(tmp_path, capsys):
    args = benchmark.parse_args(["--policies", "random", "--suites", "static", "--episodes", "1", "--workers", "64",
                                 "--out", str(tmp_path)])
    cpus = benchmark.available_cpus()
    assert args.workers == min(64, cpus)
    assert f"--workers 64 is more than the {cpus} CPUs available; using {cpus}" in capsys.readouterr().err


def test_no_more_processes_than_tasks(monkeypatch):
    started = []
    real = benchmark.concurrent.futures.ProcessPoolExecutor

    def recording(max_workers, *args, **kwargs):
        started.append(max_workers)
        return real(max_workers, *args, **kwargs)

    monkeypatch.setattr(benchmark.concurrent.futures, "ProcessPoolExecutor", recording)
    rows = benchmark.run_benchmark(["random"], ["static"], 3, workers=2, progress=False)  # chunk 1: 3 tasks
    assert started == [2] and len(rows) == 3
    started.clear()
    rows = benchmark.run_benchmark(["random", "route-follow"], ["clear"], 1, workers=8, progress=False)
    assert started == [2] and [r["policy"] for r in rows] == ["random", "route-follow"]
    started.clear()
    benchmark.run_benchmark(["random"], ["static"], 1, workers=2, progress=False)  # one task: no pool
    assert started == []


def test_a_failed_write_keeps_the_previous_file(tmp_path, monkeypatch):
    path = tmp_path / "results.csv"
    path.write_text("previous\n")

    def broken(self, row):
        raise OSError("disk full")

    monkeypatch.setattr(csv.DictWriter, "writerow", broken)
    with pytest.raises(OSError, match="disk full"):
        benchmark.write_csv(path, [{"policy": "x"}], ("policy",))
    assert path.read_text() == "previous\n"
    assert os.listdir(tmp_path) == ["results.csv"]  # no temporary file left


def _stale_outputs(out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    for name in benchmark.OUTPUTS:
        (out / name).write_bytes(b"stale " + name.encode())
    return {name: (out / name).read_bytes() for name in benchmark.OUTPUTS}


def test_ctrl_c_writes_the_finished_episodes_and_exits_130(tmp_path, monkeypatch):
    out = tmp_path / "bench"
    stale = _stale_outputs(out)
    real, calls = benchmark.run_episode, []

    def interrupted_third(*args, **kwargs):
        calls.append(args)
        if len(calls) == 4:  # chunk-major: static 0, dynamic 0, static 1 finish; dynamic 1 is interrupted
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(benchmark, "run_episode", interrupted_third)
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run(["--policies", "random", "--suites", "static,dynamic", "--episodes", "2", "--workers", "1",
                       "--no-progress", "--out", str(out)])
    assert exit_info.value.code == 130
    episodes = _read(out / "episodes.csv")
    assert [(e["suite"], e["episode"]) for e in episodes] == [("static-v1", "0"), ("static-v1", "1"),
                                                              ("dynamic-v1", "0")]
    results = _read(out / "results.csv")
    assert [(r["suite"], r["episodes"], r["complete"]) for r in results] == [("static-v1", "2", "True"),
                                                                             ("dynamic-v1", "1", "False")]
    for name in benchmark.OUTPUTS:  # every file is this run's, none the previous run's
        assert (out / name).read_bytes() != stale[name]
    assert sorted(os.listdir(out)) == sorted([*benchmark.OUTPUTS, *journal.FILES])


def test_interrupted_before_any_episode_leaves_no_stale_plots(tmp_path, monkeypatch):
    out = tmp_path / "bench"
    _stale_outputs(out)

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(benchmark, "run_episode", interrupt)
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "1", "--workers", "1",
                       "--no-progress", "--out", str(out)])
    assert exit_info.value.code == 130
    assert _read(out / "episodes.csv") == [] and _read(out / "results.csv") == []
    assert sorted(os.listdir(out)) == sorted(["episodes.csv", "results.csv", *journal.FILES])


def test_a_failing_policy_keeps_the_episodes_before_it(tmp_path, monkeypatch):
    out = tmp_path / "bench"
    real, calls = benchmark.run_episode, []

    def failing_second(*args, **kwargs):
        calls.append(args)
        if len(calls) == 2:
            raise RuntimeError("policy bug")
        return real(*args, **kwargs)

    monkeypatch.setattr(benchmark, "run_episode", failing_second)
    with pytest.raises(RuntimeError, match="policy bug"):
        benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "3", "--workers", "1",
                       "--no-progress", "--out", str(out)])
    assert [e["episode"] for e in _read(out / "episodes.csv")] == ["0"]
    assert [r["complete"] for r in _read(out / "results.csv")] == ["False"]


def test_sigint_to_a_parallel_run_keeps_finished_episodes(tmp_path):
    """A real SIGINT to the parent of two workers, once the progress bar shows finished episodes."""
    out, episodes = tmp_path / "bench", 4000
    process = subprocess.Popen([sys.executable, "-m", "baselines.bench.benchmark", "--policies", "random", "--suites",
                                "static", "--episodes", str(episodes), "--workers", "2", "--out", str(out)],
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "PYTHONPATH": str(ROOT)},
                               # a shell starts background jobs with SIGINT ignored, and the child would inherit it
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    progress, seen = threading.Event(), []

    def watch():
        for chunk in iter(lambda: process.stderr.read(1), ""):
            seen.append(chunk)
            if re.search(r"\b[1-9]\d*/\d+", "".join(seen[-200:])):
                progress.set()
        progress.set()

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    assert progress.wait(120), "no progress"
    process.send_signal(signal.SIGINT)
    process.wait(timeout=120)
    watcher.join(timeout=30)  # the watcher alone reads stderr, to its end
    stdout = process.stdout.read()
    assert process.returncode == 130, "".join(seen)
    rows = _read(out / "episodes.csv")
    assert 0 < len(rows) < episodes
    assert len({r["episode"] for r in rows}) == len(rows)  # each finished task collected once
    seeds = get_suite("static").seeds(episodes, split="test")  # the benchmark's default split
    assert all(int(r["seed"]) == seeds[int(r["episode"])] for r in rows)
    assert [int(r["episode"]) for r in rows] == sorted(int(r["episode"]) for r in rows)
    assert [(r["episodes"], r["complete"]) for r in _read(out / "results.csv")] == [(str(len(rows)), "False")]
    assert (out / "summary.png").stat().st_size > 10_000 and "interrupted" in "".join(seen)
    assert f"{len(rows)} of {episodes} episodes" in stdout
