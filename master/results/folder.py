"""An output folder claimed by one run at a time.

:func:`claim` creates the folder, checks that files can be written in it (before any FMU is
touched, so a bad ``--out`` costs nothing) and holds an exclusive lock on ``.ttbi.lock`` in it
while the run writes there. The lock is an ``fcntl.flock`` on that file, so the kernel releases
it when the holder exits in any way (no stale locks); the file itself records who holds it
(pid, host, command, start time) for the refusal message of a second run. ``force`` proceeds
without the lock (the files are still written atomically, so each is whole; the last one wins).
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

from master.errors import TtbiError

LOCK_NAME = ".ttbi.lock"


class FolderInUse(TtbiError):
    """Another process holds the output folder; ``holder`` is what it recorded."""

    def __init__(self, folder: Path, holder: dict):
        self.folder, self.holder = folder, holder
        who = (f"pid {holder.get('pid', '?')} on {holder.get('host', '?')}: {holder.get('command', '?')}, "
               f"started {holder.get('started', '?')}")
        super().__init__(f"{folder} is in use by another run ({who}); wait for it, choose another "
                         f"--out, or give --force")


def writable_folder(out: str | Path) -> Path:
    """``out`` created (with its parents) and checked for write access; raises TtbiError
    naming the folder and the reason."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".ttbi-write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise TtbiError(f"cannot write results to {out}: {exc.strerror or exc}") from None
    return out


def _holder(path: Path) -> dict:
    try:
        return json.loads(path.read_text() or "{}")
    except (OSError, ValueError):
        return {}


@contextlib.contextmanager
def claim(out: str | Path, force: bool = False):
    """Hold ``out`` for one run (see the module docstring); yields the folder's Path."""
    out = writable_folder(out)
    if force:
        yield out
        return
    path = out / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FolderInUse(out, _holder(path)) from None
        me = {"pid": os.getpid(), "host": socket.gethostname(), "command": " ".join(sys.argv),
              "started": time.strftime("%Y-%m-%d %H:%M:%S")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(me).encode(), 0)
        try:
            yield out
        finally:
            os.ftruncate(fd, 0)
    finally:
        os.close(fd)     # releases the lock
