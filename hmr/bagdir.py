"""A run's bag directory: claimed before the first process starts, held until the run ends.

`claim(path, overwrite)` gives the run its directory with the run lock held (an exclusive flock on
`.hmr-run.lock` in it, its holder's pid inside; the kernel drops it when the holder dies, however
it dies). `--overwrite` can never destroy: it empties only a directory that is an hmr bag - a
`scenario.yaml` and nothing but what a run and `hmr report` write - and that no live run holds.
Links inside are removed, never followed. Everything else is a BagDirError naming what is in the way.
`check_disk_space` refuses a run its file system has no room for, before anything is claimed."""

from __future__ import annotations

import fcntl
import os
import shutil
import stat
from pathlib import Path
from typing import IO

RUN_LOCK = ".hmr-run.lock"
# What a run writes into its directory (the launcher, the nodes, the recorder, `hmr report`); and
# `hmr bag recover`: the cut-off original it keeps (<name>.mcap.cut), its unfinished output if cut off.
RUN_ENTRIES = frozenset(
    {
        "scenario.yaml",
        "metadata.yaml",
        "summary.json",
        "exit.json",
        "pids.json",
        "params",
        "logs",
        "stats",
        "profile",
        "report",
        ".hmr-auth-key",  # (the run's secret, hmr_runtime.auth.KEY_FILE: left behind by a killed launcher)
    }
)
RUN_SUFFIXES = (".mcap", ".mcap.cut")
RUN_PREFIXES = (".report.partial-", ".recover.partial-")


class BagDirError(ValueError):
    """The bag directory cannot be used (the message says why and what is in the way)."""


class RunLock:
    """The run lock of bag directory `path` (which must exist), held until release() or the
    holder's death. Raises BagDirError if a live run holds it."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path) / RUN_LOCK
        try:  # never through a link (another user's link would have us write where it points)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as e:
            raise BagDirError(f"{self.path}: cannot be the run lock ({e.strerror})") from None
        f: IO[str] = os.fdopen(fd, "r+")
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            f.close()
            raise BagDirError(f"{self.path}: the run lock is not a regular file")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = f.read().strip() or "?"
            f.close()
            raise BagDirError(
                f"{path} is in use by a live run (pid {holder}) or a reader (hmr rehearse); choose another --bag"
            ) from None
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
        self._file: IO[str] | None = f

    def fileno(self) -> int:
        if self._file is None:
            raise ValueError("the run lock is released")
        return self._file.fileno()

    def release(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


class ReadLock:
    """A reader's hold on bag directory `path` (a shared lock on its run lock): no run can claim
    it (`--overwrite` would empty it) while it is read; other readers may hold it too. Raises
    BagDirError if a live run holds it."""

    def __init__(self, path: str | Path) -> None:
        lock = Path(path) / RUN_LOCK
        try:
            fd = os.open(lock, os.O_RDONLY | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as e:
            raise BagDirError(f"{lock}: cannot be locked for reading ({e.strerror})") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise BagDirError(f"{lock}: the run lock is not a regular file")
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise BagDirError(f"{path} is in use by a live run; wait for it to end") from None
        self._fd: int | None = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def foreign_entries(path: Path) -> list[str]:
    """Names in path that no run writes (a report cut off leaves .report.partial-<pid>)."""
    return sorted(
        e.name
        for e in path.iterdir()
        if e.name not in RUN_ENTRIES | {RUN_LOCK}
        and not e.name.endswith(RUN_SUFFIXES)
        and not e.name.startswith(RUN_PREFIXES)
    )


def check_bag(path: Path, consequence: str) -> None:
    """BagDirError (its message ending with `consequence`) unless the directory path is an hmr bag:
    a scenario.yaml or a run lock, neither a link, and nothing else but what a run writes."""
    foreign = foreign_entries(path)
    lock_file = path / RUN_LOCK
    if lock_file.is_symlink() or (path / "scenario.yaml").is_symlink():
        raise BagDirError(f"{path} is not an hmr bag (its {RUN_LOCK} or scenario.yaml is a link): {consequence}")
    if foreign or not ((path / "scenario.yaml").is_file() or lock_file.is_file()):
        what = (
            f"it holds {', '.join(foreign[:5])}{' ...' if len(foreign) > 5 else ''}" if foreign else "no scenario.yaml"
        )
        raise BagDirError(f"{path} is not an hmr bag ({what}): {consequence}")


def check_disk_space(path: str | Path, need_bytes: int, free_bytes: int | None = None, freed_bytes: int = 0) -> None:
    """BagDirError if the file system of bag directory `path` (or of its nearest existing parent)
    has less than need_bytes free (free_bytes: what it has; default: asked of the system), counting
    freed_bytes more (what --overwrite deletes)."""
    path = Path(path)
    if free_bytes is None:
        where = path.absolute()
        while not where.exists() and where != where.parent:
            where = where.parent
        free_bytes = shutil.disk_usage(where).free
    if free_bytes + freed_bytes < need_bytes:
        freed = f" (+ {freed_bytes / 1e6:.1f} MB in the bag it replaces)" if freed_bytes else ""
        raise BagDirError(
            f"not enough disk space for the bag {path}: {free_bytes / 1e6:.1f} MB free on its file system{freed}, "
            f"the run needs about {need_bytes / 1e6:.1f} MB (an estimate from its duration, rate and topics); free "
            "some space, shorten duration_s or choose another --bag"
        )


def size_of(path: str | Path) -> int:
    """Bytes in the regular files under directory path (links not followed; 0 if it is none)."""
    path = Path(path)
    if path.is_symlink() or not path.is_dir():
        return 0
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            try:
                st = os.lstat(os.path.join(root, name))
            except OSError:
                continue
            total += st.st_size if stat.S_ISREG(st.st_mode) else 0
    return total


def claim(path: str | Path, overwrite: bool) -> RunLock:
    """The run's bag directory, created or (overwrite) emptied, with its run lock held."""
    try:
        return _claim(Path(path), overwrite)
    except OSError as e:
        raise BagDirError(f"{path}: cannot be used as the bag directory ({e.strerror or e})") from None


def _claim(path: Path, overwrite: bool) -> RunLock:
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
    check_bag(path, "--overwrite replaces only a bag; nothing was deleted")
    lock = RunLock(path)  # refuses a bag a live run holds
    for entry in path.iterdir():
        if entry.name == RUN_LOCK:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)  # (does not follow links inside)
        else:
            entry.unlink()
    return lock
