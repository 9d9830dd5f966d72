"""Safe output files: atomic writes (a temporary file in the same folder, then ``os.replace``)
and a lock on an output folder while a run writes it."""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "atomic_write_text", "output_lock"]


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same folder, same suffix) to write to; on success it
    replaces ``path`` in one step (``os.replace``), on an exception it is removed. A reader
    sees the old file or the new one, never a mixture."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}", dir=target.parent
    )
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


@contextlib.contextmanager
def output_lock(out_dir: str | Path, name: str) -> Iterator[None]:
    """Hold ``out_dir/.icmpc-<name>.lock`` (an exclusive ``flock``) while a run of section
    ``name`` writes into ``out_dir``. A second run into the same folder says that it waits and
    waits; the lock goes with the process (no stale locks)."""
    root = Path(out_dir)
    root.mkdir(parents=True, exist_ok=True)
    lock = root / f".icmpc-{name}.lock"
    with open(lock, "a+b") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(
                f"icmpc: another run of {name} is writing into {root}; waiting for it to finish "
                f"(lock {lock})",
                file=sys.stderr,
                flush=True,
            )
            fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
