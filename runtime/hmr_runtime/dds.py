"""The DDS environment of a run: loopback-only Fast DDS profile and a ROS_DOMAIN_ID of its own."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import IO

REPO = Path(__file__).resolve().parents[2]  # runtime/hmr_runtime/dds.py -> the repository
PROFILE = Path(os.environ.get("HMR_FASTDDS_PROFILE", REPO / "ros_ws" / "config" / "fastdds_loopback.xml")).resolve()
LOCK_DIR = Path(os.environ.get("HMR_DOMAIN_LOCK_DIR", "/tmp/hmr-domain-locks"))
# Fast DDS maps a domain to UDP ports 7400 + 250 * id (+ offsets); ids above ~230 overflow.
DOMAIN_RANGE = range(20, 200)


class DomainInUse(RuntimeError):
    """The ROS_DOMAIN_ID asked for is held by another run on this host."""


class DomainLease:
    """Holds ROS_DOMAIN_ID `domain_id` for as long as this object (and its process) lives: an
    exclusive flock on a file per id, so concurrent runs and tests on this host never share a
    domain. The kernel drops the lock when the process dies, however it dies."""

    def __init__(self, preferred: int | None = None) -> None:
        self._file: IO[str] | None = None
        LOCK_DIR.mkdir(parents=True, exist_ok=True)
        candidates = [preferred] if preferred is not None else list(DOMAIN_RANGE)
        if preferred is None:
            # Spread the start point so parallel launchers do not all race for the first id.
            start = os.getpid() % len(candidates)
            candidates = candidates[start:] + candidates[:start]
        for d in candidates:
            f = open(LOCK_DIR / f"domain-{d}.lock", "w")
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.close()
                continue
            self.domain_id = d
            self._file = f
            return
        if preferred is not None:
            raise DomainInUse(f"ROS_DOMAIN_ID {preferred} is in use by another run on this host (lock {LOCK_DIR})")
        raise RuntimeError(f"no free ROS_DOMAIN_ID in {candidates[0]}..{candidates[-1]} (lock files in {LOCK_DIR})")

    def release(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def ros_environment(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for a node process: loopback-only DDS on `domain_id`."""
    env = dict(os.environ if base is None else base)
    env.update(
        {
            "ROS_DOMAIN_ID": str(domain_id),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
            "FASTDDS_DEFAULT_PROFILES_FILE": str(PROFILE),
            "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
            "PYTHONUNBUFFERED": "1",
        }
    )
    env.pop("ROS_STATIC_PEERS", None)
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env
