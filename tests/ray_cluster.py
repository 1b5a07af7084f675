"""A local 2-CPU Ray for the Ray tests, in a temp folder of its own that is removed with it after
``ray.shutdown()`` (no session files or processes are left behind). One is shared by every test that uses
conftest's ``ray_cluster`` fixture: started by the first, stopped after the last (``stop_shared_ray``)."""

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


_shared: tuple[contextlib.ExitStack, object] | None = None


def shared_ray():
    """The ``ray.init`` context of this process's shared local Ray, started if none is running."""
    global _shared
    if _shared is None:
        stack = contextlib.ExitStack()
        _shared = stack, stack.enter_context(local_ray(2))
    return _shared[1]


def stop_shared_ray() -> None:
    """Shut the shared Ray down (if it runs) and remove its folder."""
    global _shared
    if _shared is not None:
        stack, _shared = _shared[0], None
        stack.close()
