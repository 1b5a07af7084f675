"""A local 2-CPU Ray for the Ray tests: started once per test module, in a temp folder of its own that is
removed with it after ``ray.shutdown()`` (no session files or processes are left behind)."""

import contextlib
import shutil
import tempfile

import ray


@contextlib.contextmanager
def local_ray(cpus: int = 2):
    """Yield the ``ray.init`` context of a fresh local Ray on the loopback address."""
    # a short path: Ray's Unix sockets live under it, and their paths may not exceed 107 bytes
    folder = tempfile.mkdtemp(prefix="ray-", dir="/tmp")
    try:
        yield ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False, logging_level="WARNING",
                       _node_ip_address="127.0.0.1", _temp_dir=folder)
    finally:
        ray.shutdown()
        shutil.rmtree(folder, ignore_errors=True)
