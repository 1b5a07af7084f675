"""A benchmark run survives what stops it: kill -9, SIGTERM, a full disk, a second run on its folder. Its
journal keeps every finished episode, ``--resume`` completes it to the uninterrupted result, its workers die
with it, and its folder says which run it holds."""

import errno
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import bench_outputs as outputs
import pytest

from baselines.agents.policies import POLICIES
from baselines.bench import benchmark, journal

ROOT = Path(__file__).resolve().parent.parent
#: 24 episodes of two cheap policies: long enough to be killed mid-run, short enough to rerun.
RUN = ["--policies", "route-follow,random", "--suites", "static,dynamic", "--episodes", "6", "--no-progress"]


def _journaled(out: Path) -> list[dict]:
    lines = (out / journal.JOURNAL).read_text().splitlines()
    return [json.loads(line) for line in lines[1:]]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    """The outputs of ``RUN`` run start to end, in this process."""
    out = tmp_path_factory.mktemp("uninterrupted")
    benchmark.run([*RUN, "--workers", "1", "--out", str(out)])
    return out


def _start(args: list[str], out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "baselines.bench.benchmark", *args, "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})


def _wait_for_rows(process: subprocess.Popen, out: Path, rows: int = 1, timeout: float = 180) -> None:
    """Until the journal holds ``rows`` episodes (asserting that the run is still going)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        path = out / journal.JOURNAL
        if path.exists() and path.read_text().count("\n") > rows:
            return
        time.sleep(0.02)
    raise AssertionError("no episode journaled")


def _children(pid: int) -> set[int]:
    """Every live descendant of process ``pid``."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rpartition(")")[2].split()[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(pid)
    return alive


def _gone(pids: set[int], timeout: float = 30) -> set[int]:
    """The processes of ``pids`` still alive after up to ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return _alive(pids)


# --- kill -9, SIGTERM ---------------------------------------------------------------------------------
def test_kill_9_mid_run_keeps_the_journal_and_resume_gives_the_uninterrupted_result(uninterrupted, tmp_path):
    out = tmp_path / "bench"
    out.mkdir()
    for name in benchmark.OUTPUTS:  # an earlier run's outputs
        (out / name).write_bytes(b"stale")
    process = _start([*RUN, "--workers", "2"], out)
    _wait_for_rows(process, out)
    workers = _children(process.pid)
    assert workers, "no worker processes"
    process.kill()
    process.wait(timeout=30)
    assert _gone(workers) == set(), "worker processes outlived their parent"
    run = json.loads((out / journal.RUN).read_text())
    assert run["complete"] is False and run["state"] == "running" and run["arguments"]["episodes"] == 6
    assert not any((out / name).exists() for name in benchmark.OUTPUTS)  # nothing stale passes for this run's
    kept = _journaled(out)
    assert 0 < len(kept) < 24

    benchmark.run(["--resume", "--workers", "1", "--no-progress", "--out", str(out)])
    assert outputs.episodes(out) == outputs.episodes(uninterrupted)
    assert outputs.results(out) == outputs.results(uninterrupted)
    resumed = json.loads((out / journal.RUN).read_text())
    assert resumed["complete"] is True and resumed["run_id"] == run["run_id"] and len(resumed["resumed"]) == 1
    assert _journaled(out)[:len(kept)] == kept and len(_journaled(out)) == 24  # appended to, each episode once


def test_sigterm_to_two_workers_writes_the_finished_episodes_and_leaves_no_orphan(tmp_path):
    out = tmp_path / "bench"
    process = _start(["--policies", "route-follow", "--suites", "static", "--episodes", "400", "--workers", "2",
                      "--no-progress"], out)
    _wait_for_rows(process, out)
    workers = _children(process.pid)
    process.send_signal(signal.SIGTERM)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 143, stderr
    assert _gone(workers) == set(), "worker processes outlived their parent"
    assert "terminated (SIGTERM)" in stderr and "Traceback" not in stderr
    rows = outputs.episodes(out)
    assert 0 < len(rows) < 400 and len(rows) == len(_journaled(out))
    assert [(r["episodes"], r["complete"]) for r in outputs.results(out)] == [(str(len(rows)), "False")]
    run = json.loads((out / journal.RUN).read_text())
    assert (run["state"], run["complete"], run["episodes_finished"]) == ("terminated", False, len(rows))
    assert stdout.index("| policy |") < stdout.index("wrote")


def test_a_sigterm_that_a_library_turns_into_a_plain_keyboardinterrupt_still_counts_as_sigterm():
    with journal.SigtermAsInterrupt() as sigterm:
        assert type(sigterm.stopped_by(KeyboardInterrupt())) is KeyboardInterrupt  # Ctrl-C, no SIGTERM
        with pytest.raises(journal.Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler raises at the next bytecode
        # Ray's ray.get/ray.wait re-raise a handler's exception during their wait as a plain KeyboardInterrupt
        assert isinstance(sigterm.stopped_by(KeyboardInterrupt()), journal.Terminated)
        error = ValueError("boom")
        assert sigterm.stopped_by(error) is error and sigterm.stopped_by(None) is None
    assert signal.getsignal(signal.SIGTERM) is not sigterm._handle


def test_sigterm_to_the_ray_backend_exits_cleanly_and_keeps_the_journal(tmp_path):
    out = tmp_path / "bench"
    process = _start(["--policies", "route-follow", "--suites", "static", "--episodes", "400", "--workers", "2",
                      "--backend", "ray", "--no-progress"], out)
    _wait_for_rows(process, out, timeout=300)
    process.send_signal(signal.SIGTERM)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 143, stderr
    assert "terminated (SIGTERM)" in stderr and "Traceback" not in stderr and "Fatal" not in stderr
    rows = outputs.episodes(out)
    assert 0 < len(rows) < 400 and len(rows) == len(_journaled(out))
    assert json.loads((out / journal.RUN).read_text())["state"] == "terminated"


# --- resume, fresh, lock -------------------------------------------------------------------------------
def _interrupt_at(monkeypatch, call: int) -> None:
    real, calls = benchmark.run_episode, []

    def interrupted(*args, **kwargs):
        calls.append(args)
        if len(calls) == call:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(benchmark, "run_episode", interrupted)


def test_resume_after_ctrl_c_and_the_rules_of_an_unfinished_folder(uninterrupted, tmp_path, monkeypatch, capsys):
    out = tmp_path / "bench"
    with monkeypatch.context() as patch:
        _interrupt_at(patch, 9)
        with pytest.raises(SystemExit) as exit_info:
            benchmark.run([*RUN, "--workers", "1", "--out", str(out)])
    assert exit_info.value.code == 130 and len(_journaled(out)) == 8
    assert json.loads((out / journal.RUN).read_text())["state"] == "interrupted"
    capsys.readouterr()
    for args, fragment in [
        (RUN, "holds an unfinished run (8 of 24 episodes journaled"),  # a fresh run would discard it
        (["--resume", "--episodes", "7"], "--resume: --episodes 7 is not the run's"),
        (["--resume", "--policies", "random"], "--resume: --policies random is not the run's"),
        (["--resume", "--fresh"], "--resume continues the run in --out and --fresh discards it"),
    ]:
        with pytest.raises(SystemExit) as exit_info:
            benchmark.run([*args, "--workers", "1", "--out", str(out)])
        assert exit_info.value.code == 2
        assert fragment in capsys.readouterr().err
    assert len(_journaled(out)) == 8  # none of them touched the journal
    # given as they were, the run's own arguments are accepted
    benchmark.run([*RUN, "--resume", "--workers", "2", "--out", str(out)])
    assert outputs.episodes(out) == outputs.episodes(uninterrupted)
    assert outputs.results(out) == outputs.results(uninterrupted)
    benchmark.run(["--resume", "--no-progress", "--out", str(out)])  # a complete run: outputs again, nothing run
    assert outputs.episodes(out) == outputs.episodes(uninterrupted) and len(_journaled(out)) == 24


def test_fresh_discards_an_unfinished_run(tmp_path, monkeypatch):
    out = tmp_path / "bench"
    with monkeypatch.context() as patch:
        _interrupt_at(patch, 2)
        with pytest.raises(SystemExit):
            benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "3", "--workers", "1",
                           "--no-progress", "--out", str(out)])
    first = json.loads((out / journal.RUN).read_text())["run_id"]
    benchmark.run(["--policies", "route-follow", "--suites", "static", "--episodes", "2", "--workers", "1",
                   "--no-progress", "--fresh", "--out", str(out)])
    run = json.loads((out / journal.RUN).read_text())
    assert run["run_id"] != first and run["complete"] is True
    assert [r["policy"] for r in _journaled(out)] == ["route-follow"] * 2


def test_resume_refuses_a_folder_without_a_run_or_with_another_runs_journal(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run(["--resume", "--no-progress", "--out", str(tmp_path)])
    assert exit_info.value.code == 2 and "holds no run to resume" in capsys.readouterr().err
    benchmark.run(["--policies", "route-follow", "--suites", "static", "--episodes", "1", "--workers", "1",
                   "--no-progress", "--out", str(tmp_path)])
    run = json.loads((tmp_path / journal.RUN).read_text())
    (tmp_path / journal.RUN).write_text(json.dumps({**run, "run_id": "another", "complete": False}))
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run(["--resume", "--no-progress", "--out", str(tmp_path)])
    assert exit_info.value.code == 2 and f"belongs to run {run['run_id']}" in capsys.readouterr().err


def test_a_second_run_on_the_same_out_exits_2_naming_the_first(tmp_path, capsys):
    first = journal.lock(tmp_path, ["--policies", "paper", "--out", str(tmp_path)])  # as the first run holds it
    try:
        with pytest.raises(SystemExit) as exit_info:
            benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "1", "--workers", "1",
                           "--no-progress", "--out", str(tmp_path)])
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert f"--out {str(tmp_path)!r} is in use by another run (pid {os.getpid()}" in err
        assert f"uav-threat-bench --policies paper --out {tmp_path}" in err
        assert not (tmp_path / journal.RUN).exists() and not (tmp_path / "episodes.csv").exists()
    finally:
        first.close()
    benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "1", "--workers", "1",
                   "--no-progress", "--out", str(tmp_path)])  # free once the first is gone
    assert len(outputs.episodes(tmp_path)) == 1


def test_a_folder_that_cannot_be_locked_runs_with_a_warning(tmp_path, monkeypatch, capsys):
    import fcntl

    def no_locks(*args):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)  # as on NFS without a lock daemon
    benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "1", "--workers", "1",
                   "--no-progress", "--out", str(tmp_path)])
    assert f"warning: --out {str(tmp_path)!r} cannot be locked (No locks available)" in capsys.readouterr().err
    assert len(outputs.episodes(tmp_path)) == 1


# --- the journal's own rules -------------------------------------------------------------------------
def _folder(out: Path, rows: list[dict]) -> journal.RunFolder:
    folder = journal.RunFolder(out, ["x"], {"episodes": 1}, 3)
    folder.start(resume=False)
    folder.append(rows)
    folder.close()
    return folder


def test_a_line_cut_short_is_dropped_and_cut_off_on_resume(tmp_path):
    rows = [{"episode": 0, "return": 0.1 + 0.2}, {"episode": 1, "return": -1e-300}]
    _folder(tmp_path, rows)
    with open(tmp_path / journal.JOURNAL, "a") as f:
        f.write('{"episode": 2, "ret')  # killed inside a write
    folder = journal.RunFolder(tmp_path, ["x"], {}, 3)
    assert folder.start(resume=True) == rows  # floats back bit for bit
    folder.append([{"episode": 2}])
    folder.close()
    assert _journaled(tmp_path) == [*rows, {"episode": 2}]


def test_a_damaged_journal_or_run_file_is_refused(tmp_path):
    _folder(tmp_path, [{"episode": 0}, {"episode": 1}])
    lines = (tmp_path / journal.JOURNAL).read_text().splitlines()
    (tmp_path / journal.JOURNAL).write_text("\n".join([lines[0], "{garbage", lines[2]]) + "\n")
    with pytest.raises(journal.JournalError, match="damaged before its last line"):
        journal.RunFolder(tmp_path, [], {}, 3).load()
    (tmp_path / journal.RUN).write_text("[1, 2]")
    with pytest.raises(journal.JournalError, match="is not a uav-threat-bench run file"):
        journal.RunFolder(tmp_path, [], {}, 3).load()


def test_a_failed_journal_write_is_cut_off_so_the_next_one_does_not_glue_onto_it(tmp_path, monkeypatch):
    folder = journal.RunFolder(tmp_path, [], {}, 3)
    folder.start(resume=False)
    folder.append([{"episode": 0}])
    real = os.write

    def half_then_full(fd, data):
        if fd == folder._fd:
            real(fd, bytes(data[:5]))
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data)

    monkeypatch.setattr(os, "write", half_then_full)
    with pytest.raises(journal.DiskFull, match=f"disk full at {tmp_path / journal.JOURNAL}"):
        folder.append([{"episode": 1}])
    monkeypatch.undo()
    folder.append([{"episode": 1}])
    folder.close()
    assert _journaled(tmp_path) == [{"episode": 0}, {"episode": 1}] and folder.journaled == 2


# --- a full disk ---------------------------------------------------------------------------------------
def _full(path: Path) -> None:
    """Make the file written at ``path`` land on /dev/full, whose every write fails with ENOSPC."""
    path.symlink_to("/dev/full")


def test_a_full_disk_prints_the_table_keeps_the_journal_and_exits_1(uninterrupted, tmp_path, capsys):
    out = tmp_path / "bench"
    out.mkdir()
    _full(out / f".episodes.csv.{os.getpid()}.tmp")  # the outputs' temporary files (write_csv's names)
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run([*RUN, "--workers", "1", "--out", str(out)])
    assert exit_info.value.code == 1
    captured = capsys.readouterr()
    assert f"uav-threat-bench: disk full at {out / 'episodes.csv'}" in captured.err
    assert "Traceback" not in captured.err and "| route-follow | static-v1 | 6 |" in captured.out
    assert not (out / "episodes.csv").exists() and not (out / "results.csv").exists()
    assert len(_journaled(out)) == 24 and json.loads((out / journal.RUN).read_text())["complete"] is False
    benchmark.run(["--resume", "--out", str(out), "--no-progress"])  # space again: the outputs from the journal
    assert outputs.episodes(out) == outputs.episodes(uninterrupted)


def test_a_disk_that_fills_mid_run_stops_it_and_resume_completes_it(uninterrupted, tmp_path, monkeypatch,
                                                                    capsys):
    out = tmp_path / "bench"
    real, journal_writes = os.write, []

    def filling(fd, data):  # after the header and two batches, the journal finds the disk full
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            target = None
        if target == str(out / journal.JOURNAL):
            journal_writes.append(len(data))
            if len(journal_writes) > 3:
                raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data)

    with monkeypatch.context() as patch:
        patch.setattr(os, "write", filling)
        with pytest.raises(SystemExit) as exit_info:
            benchmark.run([*RUN, "--workers", "1", "--out", str(out)])
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    assert f"disk full at {out / journal.JOURNAL}; the 6 episodes journaled are in" in err
    assert len(_journaled(out)) == 6  # the header, then two batches of three
    benchmark.run(["--resume", "--workers", "1", "--out", str(out), "--no-progress"])
    assert outputs.episodes(out) == outputs.episodes(uninterrupted)


def test_the_recorder_says_disk_full_and_exits_1(tmp_path, capsys):
    from baselines.bench.record import main

    gif = tmp_path / "episode.gif"
    _full(tmp_path / f".episode.gif.{os.getpid()}.tmp")  # the recorder's temporary file
    with pytest.raises(SystemExit) as exit_info:
        main(["--policy", "route-follow", "--steps", "3", "--size", "64", "--no-progress", "--out", str(gif)])
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    assert f"disk full at {gif}" in err and "Traceback" not in err
    assert not gif.exists()


# --- the command line: defaults and suggestions --------------------------------------------------------
def test_help_shows_the_defaults_and_a_bare_run_writes_outside_the_repo(tmp_path, monkeypatch, capsys):
    with pytest.raises(SystemExit) as exit_info:
        benchmark.parse_args(["--help"])
    assert exit_info.value.code == 0
    text = re.sub(r"-\s+", "-", " ".join(capsys.readouterr().out.split()))  # argparse wraps at hyphens too
    for fragment in ("(>= 1, default: 100)", f"(default: {benchmark.DEFAULT_OUT})", "default: static,dynamic",
                     f"default: {','.join(POLICIES)}", "default: 0)"):
        assert fragment in text
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.chdir(ROOT)
    args = benchmark.parse_args(["--policies", "random", "--suites", "static", "--episodes", "1"])
    assert args.out == tmp_path / "uav-threat-bench" and args.out.is_dir()
    assert ROOT not in args.out.parents


@pytest.mark.parametrize("args, fragment", [
    (["--policies", "papr"], "unknown policy 'papr'; valid: "),
    (["--policies", "route-folow"], "did you mean 'route-follow'?"),
    (["--policies", "paper-mult"], "did you mean 'paper-multi'?"),
    (["--suites", "dynamc"], "did you mean 'dynamic'?"),
    (["--suites", "static,crosing"], "unknown suite 'crosing'; valid: "),
])
def test_a_mistyped_name_gets_a_suggestion(args, fragment, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        benchmark.parse_args(["--episodes", "1", "--out", str(tmp_path / "x"), *args])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert fragment in err and "did you mean" in err
    assert not (tmp_path / "x").exists()


def test_no_suggestion_for_a_name_close_to_nothing(tmp_path, capsys):
    with pytest.raises(SystemExit):
        benchmark.parse_args(["--policies", "qqqqqq", "--out", str(tmp_path)])
    assert "did you mean" not in capsys.readouterr().err
