"""A run's bag directory: claimed before the first process starts, held until the run ends.

`claim(path, overwrite)` gives the run its directory with the run lock held (an exclusive flock on
`.hmr-run.lock` in it, its holder's pid inside; the kernel drops it when the holder dies, however
it dies). `--overwrite` can never destroy: it empties only a directory that is an hmr bag - a
`scenario.yaml` and nothing but what a run and `hmr report` write - and that no live run holds.
Links inside are removed, never followed. Everything else is a BagDirError naming what is in the way."""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path
from typing import IO

RUN_LOCK = ".hmr-run.lock"
# What a run writes into its directory (the launcher, the nodes, the recorder, `hmr report`).
RUN_ENTRIES = frozenset(
    {"scenario.yaml", "metadata.yaml", "summary.json", "pids.json", "params", "logs", "stats", "profile", "report"}
)


class BagDirError(ValueError):
    """The bag directory cannot be used (the message says why and what is in the way)."""


class RunLock:
    """The run lock of bag directory `path` (which must exist), held until release() or the
    holder's death. Raises BagDirError if a live run holds it."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path) / RUN_LOCK
        f: IO[str] = open(self.path, "a+")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.seek(0)
            holder = f.read().strip() or "?"
            f.close()
            raise BagDirError(f"{path} is in use by a live run (pid {holder}); choose another --bag") from None
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
        self._file: IO[str] | None = f

    def release(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def foreign_entries(path: Path) -> list[str]:
    """Names in path that no run writes."""
    return sorted(
        e.name for e in path.iterdir() if e.name not in RUN_ENTRIES | {RUN_LOCK} and not e.name.endswith(".mcap")
    )


def claim(path: str | Path, overwrite: bool) -> RunLock:
    """The run's bag directory, created or (overwrite) emptied, with its run lock held."""
    path = Path(path)
    if path.is_symlink():
        raise BagDirError(f"{path} is a symbolic link: give the directory itself as --bag")
    if path.exists() and not path.is_dir():
        raise BagDirError(f"{path} exists and is not a directory")
    if not path.exists() or not any(path.iterdir()):
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise BagDirError(f"{path}: cannot create the bag directory ({err.strerror})") from None
        return RunLock(path)
    if not overwrite:
        raise BagDirError(f"{path} exists and is not empty (use --overwrite to replace an hmr bag)")
    foreign = foreign_entries(path)
    if foreign or not ((path / "scenario.yaml").is_file() or (path / RUN_LOCK).is_file()):
        what = (
            f"it holds {', '.join(foreign[:5])}{' ...' if len(foreign) > 5 else ''}" if foreign else "no scenario.yaml"
        )
        raise BagDirError(f"{path} is not an hmr bag ({what}): --overwrite replaces only a bag; nothing was deleted")
    lock = RunLock(path)  # refuses a bag a live run holds
    for entry in path.iterdir():
        if entry.name == RUN_LOCK:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)  # (does not follow links inside)
        else:
            entry.unlink()
    return lock
