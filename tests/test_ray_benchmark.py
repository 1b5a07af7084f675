"""The benchmark's Ray backend: the local backend's results, models through the object store, interrupts
that keep finished tasks, and bad input stopped before Ray starts."""

import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import bench_outputs as outputs
import numpy as np
import pytest
import ray

from baselines.agents.sb3_policy import SB3Policy
from baselines.bench import benchmark, ray_backend

ROOT = Path(__file__).resolve().parent.parent
MODEL = "sb3:models/ppo_continuous.zip"


# --- bad input: no Ray needed, none started -----------------------------------------------------------
@pytest.mark.parametrize("args, fragment", [
    (["--address", "auto"], "--address 'auto' joins a Ray cluster and needs --backend ray (got --backend local)"),
    (["--backend", "spark"], "unknown --backend 'spark'; valid: local, ray"),
    (["--backend", "ray", "--address", " "], "--address is empty"),
    (["--backend", "ray", "--address", "127.0.0.1:1"], "--address '127.0.0.1:1': nothing answers at 127.0.0.1:1"),
])
def test_bad_backend_input_exits_2_before_any_work(args, fragment, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "1", "--no-progress",
                       "--out", str(tmp_path / "x"), *args])
    assert exit_info.value.code == 2
    assert fragment in capsys.readouterr().err
    assert not (tmp_path / "x" / "episodes.csv").exists() and not ray.is_initialized()


@pytest.fixture(params=["silent", "http"])
def not_ray(request):
    """The ``HOST:PORT`` of a local server that is not Ray: one that accepts and never speaks, or an HTTP/1
    server."""
    server = socket.create_server(("127.0.0.1", 0))
    held = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            held.append(conn)
            if request.param == "http":
                conn.recv(4096)
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")

    threading.Thread(target=serve, daemon=True).start()
    yield f"127.0.0.1:{server.getsockname()[1]}"
    server.close()
    for conn in held:
        conn.close()


@pytest.mark.parametrize("auth", ["disabled", None])  # disabled: Ray retries for good; token: a misleading error
def test_an_address_where_something_else_answers_exits_2_in_seconds(not_ray, auth, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "RAY_AUTH_MODE"}
    env["PYTHONPATH"] = str(ROOT)
    if auth:
        env["RAY_AUTH_MODE"] = auth
    done = subprocess.run([sys.executable, "-m", "baselines.bench.benchmark", "--policies", "random",
                           "--suites", "static", "--episodes", "1", "--no-progress", "--backend", "ray",
                           "--address", not_ray, "--out", str(tmp_path / "x")], cwd=ROOT, capture_output=True,
                          text=True, timeout=180, env=env)
    assert done.returncode == 2, done.stderr
    assert f"something answers at {not_ray}, but not a Ray cluster" in done.stderr
    assert not (tmp_path / "x" / "episodes.csv").exists()


def test_missing_ray_names_the_distributed_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    monkeypatch.delitem(sys.modules, "baselines.bench.ray_backend")
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run(["--policies", "random", "--suites", "static", "--episodes", "1", "--no-progress",
                       "--backend", "ray", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--backend ray needs Ray" in err and 'pip install -e ".[distributed]"' in err
    assert not (tmp_path / "episodes.csv").exists()


def test_a_model_package_loads_without_its_source_files(tmp_path):
    source = tmp_path / "source"
    source.mkdir()
    for name in ("ppo_continuous.zip", "ppo_continuous.vecnormalize.npz", "ppo_continuous.vecnormalize.pkl"):
        (source / name).write_bytes((ROOT / "models" / name).read_bytes())
    package = ray_backend.pack_model(f"sb3:{source}/ppo_continuous.zip")
    assert sorted(package.files) == ["ppo_continuous.vecnormalize.npz", "ppo_continuous.vecnormalize.pkl",
                                     "ppo_continuous.zip"]
    import gymnasium as gym

    from uav_threat_env import ENV_ID

    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=3)
    expected = SB3Policy(f"sb3:{source}/ppo_continuous.zip", env).predict(obs)[0]
    for path in source.iterdir():
        path.unlink()
    spec = ray_backend.unpack_model(package, tmp_path / "node")
    stamp = [(p.stat().st_mtime_ns, p.name) for p in (tmp_path / "node").rglob("*") if p.is_file()]
    assert ray_backend.unpack_model(package, tmp_path / "node") == spec  # a second task rewrites nothing, so
    assert [(p.stat().st_mtime_ns, p.name) for p in (tmp_path / "node").rglob("*") if p.is_file()] == stamp
    policy = SB3Policy(spec, env)  # the per-process model cache keeps its key
    assert policy.obs_stats is not None and np.array_equal(policy.predict(obs)[0], expected)
    env.close()


# --- on a local 2-CPU Ray -------------------------------------------------------------------------------
def test_the_suites_ray_workers_share_the_cores_as_equals(ray_cluster):
    """conftest's ``RAY_worker_niceness=0`` reaches the workers (Ray's default, 15, starves them under load)."""
    assert ray.get(ray.remote(lambda: os.nice(0)).remote()) == 0


def test_ray_backend_gives_the_local_backends_results(ray_cluster, tmp_path):
    common = ["--policies", f"route-follow,paper,{MODEL}", "--suites", "mixed", "--episodes", "2", "--no-progress"]
    benchmark.run([*common, "--workers", "1", "--out", str(tmp_path / "local")])  # in this process
    results = benchmark.run([*common, "--workers", "2", "--backend", "ray", "--out", str(tmp_path / "ray")])
    assert len(results) == 3 and ray.is_initialized()  # the fixture's Ray, used and left running
    assert outputs.episodes(tmp_path / "ray") == outputs.episodes(tmp_path / "local")
    assert outputs.results(tmp_path / "ray") == outputs.results(tmp_path / "local")
    assert {r["policy"] for r in outputs.episodes(tmp_path / "ray")} == {"route-follow", "paper", MODEL}


def test_join_a_running_cluster_with_address(ray_cluster, tmp_path):
    common = ["--policies", "route-follow", "--suites", "static", "--episodes", "2", "--no-progress"]
    benchmark.run([*common, "--workers", "1", "--out", str(tmp_path / "local")])
    done = subprocess.run([sys.executable, "-m", "baselines.bench.benchmark", *common, "--backend", "ray",
                           "--address", ray_cluster.address_info["gcs_address"], "--out", str(tmp_path / "ray")],
                          cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    assert "Ray, 2 task(s) at once on 2 CPUs of 1 node(s)" in done.stdout
    assert outputs.episodes(tmp_path / "ray") == outputs.episodes(tmp_path / "local")


def test_an_interrupt_keeps_the_finished_tasks(ray_cluster):
    tasks = benchmark.make_tasks(["route-follow"], ["static"], 6, 0, 1)
    executor = ray_backend.RayExecutor.connect(benchmark.run_task, 2)
    rows, counted = [], []

    def interrupting_bar(n):
        counted.append(n)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        executor.run(tasks, rows, interrupting_bar)
    assert 1 <= len(rows) < len(tasks) and counted == [1]
    assert len({r["episode"] for r in rows}) == len(rows)  # each finished task collected once
    expected = benchmark.run_benchmark(["route-follow"], ["static"], 6, progress=False)
    by_episode = {r["episode"]: r for r in expected}
    for row in rows:
        assert {k: v for k, v in row.items() if k not in benchmark.TIMING_COLUMNS} == \
            {k: v for k, v in by_episode[row["episode"]].items() if k not in benchmark.TIMING_COLUMNS}
