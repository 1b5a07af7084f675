"""A benchmark run's folder: its lock, its identity (``run.json``) and its journal of finished episodes
(``episodes.jsonl``), so that a run killed in any way keeps every episode journaled and can be resumed.

- ``.lock``: held with ``fcntl.flock`` for the whole run (the kernel drops it when the process dies, even by
  SIGKILL); it holds the holder's pid, host, start time and arguments, so a second run can name the first.
- ``run.json``: written before any episode with ``complete: false`` and rewritten last: the run's id, command
  line, arguments, start time (and each resume's time and command line), episodes finished and its state
  (``running``, ``complete``, ``incomplete``, ``interrupted``, ``terminated``, ``disk full``, ``failed``).
  Outputs in the folder belong to this run only when it says ``complete: true``.
- ``episodes.jsonl``: a header line naming the run, then one JSON object per finished episode, appended a
  batch at a time with ``O_APPEND`` and fsynced before the batch counts as done. A line cut short by a kill or
  a full disk is dropped (and cut off) when the journal is read back; JSON floats round-trip exactly.

The lock needs ``fcntl.flock`` (POSIX); elsewhere a run goes on without it, with a warning.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import json
import os
import signal
import socket
import uuid
from pathlib import Path

#: The files of a run folder besides the benchmark's outputs.
LOCK, RUN, JOURNAL = ".lock", "run.json", "episodes.jsonl"
FILES = (LOCK, RUN, JOURNAL)
#: The ``run.json`` arguments that fix a run's episodes: a resumed run must have the same.
IDENTITY = ("policies", "suites", "episodes", "split", "seed_offset", "torch_threads")
_HEADER = "uav-threat-bench episodes"
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT)


class FolderInUse(RuntimeError):
    """Another live run holds the folder's lock."""


class LockUnavailable(OSError):
    """The folder's file system (or this platform) cannot lock files."""


class JournalError(ValueError):
    """A run folder whose ``run.json`` or journal cannot be resumed (missing, damaged, another run's)."""


class DiskFull(OSError):
    """No space left while writing ``path``."""

    def __init__(self, path) -> None:
        super().__init__(errno.ENOSPC, "disk full", str(path))
        self.path = Path(path)

    def __str__(self) -> str:
        return f"disk full at {self.path}"


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that a run stops as it does on Ctrl-C."""


@contextlib.contextmanager
def writing(path):
    """Re-raise a no-space ``OSError`` (ENOSPC, EDQUOT) inside the block as ``DiskFull(path)``."""
    try:
        yield
    except DiskFull:
        raise
    except OSError as error:
        if error.errno in _NO_SPACE:
            raise DiskFull(path) from error
        raise


class SigtermAsInterrupt:
    """A context in which SIGTERM raises ``Terminated`` in the main thread, once (a second SIGTERM is
    ignored), until ``hold()``, after which it is ignored (while the run writes what it has); the previous
    handler comes back on exit. A no-op outside the main thread. ``received`` says a SIGTERM came: Ray's
    ``ray.get``/``ray.wait`` turn an exception raised by a signal handler during their wait into a plain
    ``KeyboardInterrupt``, so the exception's type alone cannot tell SIGTERM from Ctrl-C."""

    def __init__(self) -> None:
        self.raising = True
        self.received = False
        self._previous = None

    def _handle(self, signum, frame) -> None:
        self.received = True
        if self.raising:
            self.raising = False
            raise Terminated("SIGTERM")

    def stopped_by(self, error: BaseException | None) -> BaseException | None:
        """``error``, or ``Terminated`` in its place when it is a ``KeyboardInterrupt`` after a SIGTERM."""
        if self.received and isinstance(error, KeyboardInterrupt) and not isinstance(error, Terminated):
            return Terminated("SIGTERM")
        return error

    def hold(self) -> None:
        self.raising = False

    def __enter__(self) -> SigtermAsInterrupt:
        try:
            self._previous = signal.signal(signal.SIGTERM, self._handle)
        except ValueError:  # not the main thread
            self._previous = None
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


def _version() -> str | None:
    """The installed version of this project, if any."""
    from importlib import metadata

    try:
        return metadata.version("uav-threat-env")
    except metadata.PackageNotFoundError:
        return None


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def _write_json(path: Path, data: dict) -> None:
    """``data`` as JSON into ``path``, atomically and fsynced; DiskFull when there is no space."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with writing(path):
            with open(tmp, "w") as f:
                json.dump(data, f, indent=1)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


def read_run(out: Path) -> dict:
    """The ``run.json`` of folder ``out``; JournalError when it is missing or not a run's."""
    path = Path(out) / RUN
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise JournalError(f"{path} does not exist: {out} holds no run to resume") from None
    except (OSError, ValueError) as error:
        raise JournalError(f"{path} cannot be read: {error}") from error
    if not isinstance(data, dict) or not isinstance(data.get("arguments"), dict) or "run_id" not in data:
        raise JournalError(f"{path} is not a uav-threat-bench run file")
    return data


def lock(out: Path, argv: list[str]):
    """Take folder ``out``'s lock and return its open file (the lock lasts until it is closed or the
    process ends); FolderInUse naming the holder when another run has it, LockUnavailable where files
    cannot be locked (no ``fcntl``, or a file system without locks)."""
    try:
        import fcntl
    except ImportError:
        raise LockUnavailable(errno.ENOSYS, "this platform has no fcntl.flock", str(out)) from None
    path = Path(out) / LOCK
    f = open(path, "a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        holder = f.read().strip()
        f.close()
        try:
            info = json.loads(holder)
            who = (f"pid {info['pid']} on {info['host']}, started {info['started']}: "
                   f"uav-threat-bench {' '.join(info['argv'])}")
        except (ValueError, KeyError, TypeError):
            who = holder or "a process that has not said who it is yet"
        raise FolderInUse(f"--out {str(out)!r} is in use by another run ({who}); wait for it to finish, stop "
                          "it, or choose another --out") from None
    except OSError as error:  # ENOLCK: e.g. NFS without a lock daemon
        f.close()
        raise LockUnavailable(error.errno, error.strerror, str(path)) from error
    f.seek(0)
    f.truncate()
    f.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "started": _now(), "argv": argv}))
    f.flush()
    return f


def _read_journal(path: Path) -> tuple[str | None, list[dict], int]:
    """(run id of the header, the rows, the byte length of the whole lines) of journal ``path``; a last
    line without its newline or that does not parse was cut short and is left out. JournalError for a
    damaged line before the last."""
    data = path.read_bytes()
    lines = data.split(b"\n")
    whole = data.rfind(b"\n") + 1  # bytes up to the end of the last complete line
    complete = lines[:-1]  # the part after the last newline is empty or cut short
    if complete:
        try:
            json.loads(complete[-1])
        except ValueError:  # ends in a newline yet does not parse: torn by a crash of the machine
            whole -= len(complete[-1]) + 1
            complete = complete[:-1]
    if not complete:
        return None, [], 0
    try:
        header = json.loads(complete[0])
        rows = [json.loads(line) for line in complete[1:]]
    except ValueError as error:
        raise JournalError(f"{path} is damaged before its last line ({error}); it cannot be resumed") from error
    if not isinstance(header, dict) or header.get("journal") != _HEADER:
        raise JournalError(f"{path} is not a uav-threat-bench journal")
    return header.get("run_id"), rows, whole


class RunFolder:
    """The run in folder ``out``: ``start`` (fresh or resumed) writes ``run.json`` and opens the journal,
    ``append`` journals finished rows, ``finish`` records how the run ended. Hold ``lock(out, argv)``
    around it."""

    def __init__(self, out: Path, argv: list[str], arguments: dict, total: int) -> None:
        self.out, self.argv, self.arguments, self.total = Path(out), list(argv), dict(arguments), total
        self.journal_path = self.out / JOURNAL
        self.run: dict = {}
        self.journaled = 0
        self._fd: int | None = None
        self._whole = 0
        self._previous: dict = {}

    def unfinished(self) -> str | None:
        """A description of an unfinished run in the folder whose journal holds episodes (which a fresh
        run would discard), or None."""
        try:
            run = read_run(self.out)
            _, rows, _ = _read_journal(self.journal_path)
        except (JournalError, OSError):
            return None
        if run.get("complete") or not rows:
            return None
        return (f"an unfinished run ({len(rows)} of {run.get('episodes_requested', '?')} episodes journaled, "
                f"started {run.get('started')}, {run.get('state')})")

    def load(self) -> list[dict]:
        """The rows journaled by the run in the folder, read without changing anything; JournalError when
        there is no run, its journal is another run's or is damaged."""
        previous = read_run(self.out)
        try:
            run_id, rows, self._whole = _read_journal(self.journal_path)
        except FileNotFoundError:
            run_id, rows, self._whole = None, [], 0
        except OSError as error:
            raise JournalError(f"{self.journal_path} cannot be read: {error.strerror or error}") from error
        if run_id is not None and run_id != previous["run_id"]:
            raise JournalError(f"{self.journal_path} belongs to run {run_id}, not to the run of "
                               f"{self.out / RUN} ({previous['run_id']})")
        self._previous = previous
        return rows

    def start(self, resume: bool, stale: tuple[str, ...] = ()) -> list[dict]:
        """Write ``run.json`` (``complete: false``), remove the ``stale`` outputs of earlier runs and open the
        journal: a fresh one, or with ``resume`` the existing one, whose rows are returned (see ``load``)."""
        rows: list[dict] = []
        if resume:
            rows = self.load()
            previous = self._previous
            resumed = {"at": _now(), "argv": self.argv, "arguments": self.arguments}
            self.run = {**previous, "resumed": [*previous.get("resumed", []), resumed]}
        else:
            self.run = {"program": "uav-threat-bench", "version": _version(), "run_id": uuid.uuid4().hex,
                        "argv": self.argv, "arguments": self.arguments, "started": _now(), "resumed": []}
        self.run.update({"pid": os.getpid(), "host": socket.gethostname(), "episodes_requested": self.total,
                         "episodes_finished": len(rows), "complete": False, "state": "running", "finished": None,
                         "outputs": []})
        _write_json(self.out / RUN, self.run)
        for name in stale:
            (self.out / name).unlink(missing_ok=True)
        with writing(self.journal_path):
            if resume and self._whole:
                os.truncate(self.journal_path, self._whole)  # a line cut short would glue onto the next one
                self._fd = os.open(self.journal_path, os.O_WRONLY | os.O_APPEND)
            else:
                self._fd = os.open(self.journal_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_TRUNC, 0o644)
                self._write([{"journal": _HEADER, "run_id": self.run["run_id"]}])
        self.journaled = len(rows)
        return rows

    def _write(self, records: list[dict]) -> None:
        """``records`` as JSON lines, all or none: a failed write is cut off again, so that the next one
        cannot glue onto half a line."""
        data = "".join(json.dumps(r, default=_plain) + "\n" for r in records).encode()
        size = os.fstat(self._fd).st_size
        try:
            with writing(self.journal_path):
                view = memoryview(data)
                while view:
                    view = view[os.write(self._fd, view):]
                os.fsync(self._fd)
        except BaseException:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, size)
            raise

    def append(self, rows: list[dict]) -> None:
        """Journal ``rows`` (finished episodes) durably: they are on disk when this returns."""
        if rows:
            self._write(rows)
            self.journaled += len(rows)

    def finish(self, state: str, complete: bool, outputs: tuple[str, ...] = ()) -> None:
        """Rewrite ``run.json`` with how the run ended (``complete`` only once every output is written)."""
        self.run.update({"episodes_finished": self.journaled, "complete": complete, "state": state,
                         "finished": _now(), "outputs": list(outputs)})
        _write_json(self.out / RUN, self.run)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _plain(value):
    """JSON for numpy scalars: their Python value."""
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
