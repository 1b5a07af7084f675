"""The benchmark's Ray backend (``uav-threat-bench --backend ray [--address auto|HOST:PORT]``): the same
tasks as the local backend (``baselines.bench.benchmark.Task``: a chunk of one policy's episodes on one suite), run
by the same function (``baselines.bench.benchmark.run_task``, handed in, so this module does not import the
benchmark) as Ray tasks of one CPU each on a local Ray or on a cluster.

SB3 models travel through Ray's object store, so the workers need no shared folder: the driver reads each
``sb3:`` model's files (the zip, its VecNormalize statistics: the metadata's, rl-zoo3's or the spec's) and
``ray.put``s them once; a worker process fetches them on its first task of that model, writes them under its
node's Ray temp folder (content-addressed, so workers of one node share the copy) and keeps the rewritten
spec, so a worker unpacks a model once and ``baselines.agents.sb3_policy`` loads it once per worker process. The
rows keep the spec the user gave. torch's threads are set in each worker (``Task.torch_threads``).

Every node needs this package (the same version) installed; Ray ships tasks, not code.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import socket
import sys
from pathlib import Path

import ray

from baselines.agents.sb3_policy import PREFIX, ZOO_VECNORMALIZE, describe_model, parse_spec, statistics_files

#: Folder of the unpacked models, under a node's Ray temp folder.
MODEL_FOLDER = "uav-threat-models"


@dataclasses.dataclass(frozen=True)
class ModelPackage:
    """The files an ``sb3:`` spec loads, by path relative to the zip's folder (``spec-stats/NAME`` for a
    statistics file the spec names), and how the spec's parts map onto them."""

    digest: str
    files: dict[str, bytes]
    zip_name: str
    algo: str | None
    spec_stats: str | None

    def spec(self, folder: Path) -> str:
        """The spec loading these files unpacked in ``folder``."""
        spec = f"{PREFIX}{folder / self.zip_name}"
        if self.algo:
            spec += f":{self.algo}"
        if self.spec_stats:
            spec += f":{folder / self.spec_stats}"
        return spec


def pack_model(spec: str) -> ModelPackage:
    """The files of model ``spec`` (checked as ``describe_model`` checks them) with a digest of their
    contents."""
    parsed = parse_spec(spec)
    info = describe_model(parsed)
    folder = info.path.parent
    names = {info.path.name: info.path}
    if info.metadata and info.metadata.get("vecnormalize"):
        names[os.path.normpath(info.metadata["vecnormalize"])] = folder / info.metadata["vecnormalize"]
    zoo = folder.joinpath(*ZOO_VECNORMALIZE)
    if zoo.is_file():
        names[os.path.join(*ZOO_VECNORMALIZE)] = zoo
    spec_stats = None
    if parsed.vecnormalize is not None:
        spec_stats = os.path.join("spec-stats", parsed.vecnormalize.name)
        names[spec_stats] = parsed.vecnormalize
    for name, path in list(names.items()):  # statistics travel with their .npz / .pkl twin
        for twin in statistics_files(path) if name != info.path.name else ():
            names[str(Path(name).with_suffix(twin.suffix))] = twin
    files = {name: Path(path).read_bytes() for name, path in names.items()}
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return ModelPackage(digest.hexdigest()[:32], files, info.path.name, parsed.algo, spec_stats)


def unpack_model(package: ModelPackage, root: Path) -> str:
    """Write ``package`` into ``root/DIGEST/`` (each file atomically, skipped when already there) and return
    the spec that loads it."""
    folder = Path(root) / package.digest
    for name, data in package.files.items():
        path = folder / name
        if path.is_file() and path.stat().st_size == len(data):
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, path)
    return package.spec(folder)


#: In a worker process: model digest -> the spec of its unpacked copy.
_UNPACKED: dict[str, str] = {}


def _worker_spec(digest: str, package_ref: list) -> str:
    if digest not in _UNPACKED:
        root = Path(ray.get_runtime_context().get_temp_dir()) / MODEL_FOLDER
        _UNPACKED[digest] = unpack_model(ray.get(package_ref[0]), root)
    return _UNPACKED[digest]


@ray.remote(num_cpus=1)
def _run_remote(run_task, task, model: tuple[str, list] | None) -> list[dict]:
    """``run_task(task)`` in a Ray worker; ``model`` is (digest, [ObjectRef of its ModelPackage]) for an SB3
    policy (inside a list, so Ray hands the reference over unresolved and only a worker without the model
    fetches it)."""
    if model is None:
        return run_task(task)
    rows = run_task(dataclasses.replace(task, policy=_worker_spec(*model)))
    for row in rows:
        row["policy"] = task.policy
    return rows


def check_address(address: str | None, timeout: float = 5.0) -> None:
    """ConnectionError unless a Ray cluster answers at a ``HOST:PORT`` address (``auto``, ``ray://...`` and None
    are left to ``ray.init``): Ray itself retries an unreachable address for minutes, and one where something
    else answers for good."""
    host, sep, port = (address or "").rpartition(":")
    if not sep or not host or not port.isdigit() or address.startswith("ray://"):
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as error:
        raise ConnectionError(f"nothing answers at {host}:{port} ({error.strerror or error}); start the "
                              "cluster's head with `ray start --head` and pass the address it prints") from None
    _check_gcs(f"{host}:{port}", timeout)


def _check_gcs(address: str, timeout: float) -> None:
    """ConnectionError unless a Ray GCS answers a gRPC call at ``address`` within ``timeout`` seconds (any
    reply, a refusal for a missing auth token included): ``ray.init`` retries anything else for good. Left
    to ``ray.init`` under ``RAY_USE_TLS``, which this plain channel cannot speak."""
    if os.environ.get("RAY_USE_TLS", "0").lower() in ("1", "true"):
        return
    import grpc
    from ray.core.generated import gcs_service_pb2, gcs_service_pb2_grpc

    channel = grpc.insecure_channel(address)
    try:
        gcs_service_pb2_grpc.NodeInfoGcsServiceStub(channel).GetClusterId(gcs_service_pb2.GetClusterIdRequest(),
                                                                           timeout=timeout)
    except grpc.RpcError as error:
        code = error.code()
        if code in (grpc.StatusCode.DEADLINE_EXCEEDED, grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.UNIMPLEMENTED):
            why = f"no answer within {timeout:g} s" if code == grpc.StatusCode.DEADLINE_EXCEEDED else code.name
            raise ConnectionError(f"something answers at {address}, but not a Ray cluster ({why}); pass the "
                                  "address `ray start --head` prints (its GCS port, 6379 by default)") from None
    finally:
        channel.close()


class RayExecutor:
    """``baselines.bench.benchmark.Executor`` on Ray: at most ``workers`` tasks in flight, collected as they
    finish. Build it with ``connect``."""

    def __init__(self, run_task, workers: int, started: bool, where: str) -> None:
        self.run_task = run_task
        self.workers = workers
        self.started = started  # this executor started the local Ray, so close() stops it
        self.where = where

    @classmethod
    def connect(cls, run_task, workers: int | None, address: str | None = None) -> RayExecutor:
        """An executor running ``run_task(task)`` per task on the cluster at ``address`` (``workers``
        default: its CPUs), or on a local Ray it starts with ``workers`` CPUs; a Ray this process is
        already connected to is used as it is. ConnectionError when the cluster cannot be reached."""
        started = False
        if not ray.is_initialized():
            try:
                check_address(address)
                if address is None:
                    ray.init(num_cpus=workers or 1, include_dashboard=False, log_to_driver=False,
                             logging_level="WARNING")
                else:
                    ray.init(address=address, log_to_driver=False, logging_level="WARNING")
            except (ConnectionError, RuntimeError, ValueError) as error:
                where = f"the Ray cluster at --address {address!r}" if address else "a local Ray"
                raise ConnectionError(f"cannot connect to {where}: {error}") from error
            started = address is None
        cpus = int(ray.cluster_resources().get("CPU", 0))
        if cpus < 1:
            raise ConnectionError(f"the Ray cluster at {address or 'this process'} has no CPUs for tasks")
        if workers is None:
            workers = cpus
        elif workers > cpus:
            print(f"uav-threat-bench: warning: --workers {workers} is more than the {cpus} CPUs of the Ray "
                  f"cluster; using {cpus}", file=sys.stderr)
            workers = cpus
        nodes = sum(1 for node in ray.nodes() if node.get("Alive"))
        return cls(run_task, workers, started, f"Ray, {workers} task(s) at once on {cpus} CPUs of {nodes} node(s)")

    def describe(self) -> str:
        return self.where

    def run(self, tasks: list, rows: list[dict], bar) -> None:
        packages = {}
        for policy in dict.fromkeys(task.policy for task in tasks):
            if policy.startswith(PREFIX):
                package = pack_model(policy)
                packages[policy] = (package.digest, [ray.put(package)])
        queue = list(enumerate(tasks))[::-1]
        running: dict = {}  # ObjectRef -> task index, left before its rows are added: none is added twice
        try:
            while queue or running:
                while queue and len(running) < self.workers:
                    i, task = queue.pop()
                    running[_run_remote.remote(self.run_task, task, packages.get(task.policy))] = i
                done, _ = ray.wait(list(running), num_returns=1)
                for ref in done:
                    i = running.pop(ref)
                    rows.extend(ray.get(ref))
                    bar(len(tasks[i].episodes))
        except BaseException:
            self._keep_finished(running, rows)
            raise

    @staticmethod
    def _keep_finished(running: dict, rows: list[dict]) -> None:
        """Cancel the running tasks, adding the rows of those that finished meanwhile."""
        done, _ = ray.wait(list(running), num_returns=len(running), timeout=0) if running else ([], [])
        for ref in done:
            running.pop(ref)
            try:
                rows.extend(ray.get(ref))
            except Exception:  # a failed or interrupted task has no rows to keep
                pass
        for ref in running:
            ray.cancel(ref, force=True)

    def close(self) -> None:
        if self.started:
            ray.shutdown()
