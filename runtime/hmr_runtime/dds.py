"""The DDS environment of a run: loopback-only Fast DDS profile and a ROS_DOMAIN_ID of its own."""

from __future__ import annotations

import fcntl
import math
import os
import xml.etree.ElementTree as ET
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
    """Holds ROS_DOMAIN_ID `domain_id` for as long as this object (and its process) lives, with
    flocks on files per id, so concurrent runs and tests on this host never share a domain's
    topics. The kernel drops the locks when the process dies, however it dies.

    A domain picked here (no `preferred`), or given for the root namespace, is held whole (an
    exclusive lock: no one else's run is on it - a root graph's recorder records every topic of
    the domain). A domain given with a namespace is held for that namespace: a shared lock on the
    domain and an exclusive one on (domain, namespace) - two graphs in different namespaces
    (--namespace /rig1, /rig2) share a domain as two rigs do, a second graph in the same namespace
    is refused. (Nested namespaces, /rig1 and /rig1/a, are not told apart: do not nest rigs.)"""

    def __init__(self, preferred: int | None = None, namespace: str = "/") -> None:
        self._files: list[IO[str]] = []
        LOCK_DIR.mkdir(parents=True, exist_ok=True)
        if preferred is not None:
            # (the root namespace's graph takes the domain whole: its recorder records every topic on it)
            if namespace == "/":
                taken = self._lock(f"domain-{preferred}.lock", fcntl.LOCK_EX)
            else:
                ns_tag = namespace.strip("/").replace("/", ".")
                taken = self._lock(f"domain-{preferred}.lock", fcntl.LOCK_SH) and self._lock(
                    f"domain-{preferred}.ns-{ns_tag}.lock", fcntl.LOCK_EX
                )
            if not taken:
                self.release()
                where = "" if namespace == "/" else f" in namespace {namespace}"
                raise DomainInUse(
                    f"ROS_DOMAIN_ID {preferred} is in use{where} by another run on this host (lock {LOCK_DIR})"
                )
            self.domain_id = preferred
            return
        candidates = list(DOMAIN_RANGE)
        # Spread the start point so parallel launchers do not all race for the first id.
        start = os.getpid() % len(candidates)
        for d in candidates[start:] + candidates[:start]:
            if self._lock(f"domain-{d}.lock", fcntl.LOCK_EX):
                self.domain_id = d
                return
        raise RuntimeError(f"no free ROS_DOMAIN_ID in {candidates[0]}..{candidates[-1]} (lock files in {LOCK_DIR})")

    def _lock(self, name: str, how: int) -> bool:
        f = open(LOCK_DIR / name, "w")
        try:
            fcntl.flock(f, how | fcntl.LOCK_NB)
        except OSError:
            f.close()
            return False
        self._files.append(f)
        return True

    def release(self) -> None:
        for f in self._files:
            f.close()
        self._files = []


# A paused process (SIGSTOP, a GC pause, a VM stall) sends no DDS announcements; once its
# participant lease runs out its peers drop it, and what it publishes when it resumes is lost
# while they rediscover it. So a run's lease outlasts its lockstep timeout by this margin: a
# pause the stepper tolerates is one DDS tolerates too. (A node that dies on this host is seen at
# once by the stepper, from its process, not from the lease: hmr_runtime.lockstep.)
LEASE_MARGIN_S = 5.0
_NS = "http://www.eprosima.com"


def profile_with_lease(path: Path, lease_s: float, base: Path = PROFILE) -> Path:
    """Write to `path` the Fast DDS profile `base` with every participant's lease duration set to
    lease_s (rounded up to whole seconds) and its announcement period to a third of it (at most
    3 s, the Fast DDS default): the profile of one run (`hmr run` writes it to BAG/params/)."""
    ET.register_namespace("", _NS)
    tree = ET.parse(base)
    lease = max(1, math.ceil(lease_s))
    found = 0
    for disc in tree.getroot().iter(f"{{{_NS}}}discovery_config"):
        for tag, value in (("leaseDuration", lease), ("leaseAnnouncement", max(1, min(3, lease // 3)))):
            el = disc.find(f"{{{_NS}}}{tag}")
            if el is None:
                el = ET.SubElement(disc, f"{{{_NS}}}{tag}")
            for child in list(el):
                el.remove(child)
            ET.SubElement(el, f"{{{_NS}}}sec").text = str(value)
        found += 1
    if not found:
        raise ValueError(f"{base}: no participant discovery_config to set the lease duration in")
    path.parent.mkdir(parents=True, exist_ok=True)
    tree.write(path, encoding="UTF-8", xml_declaration=True)
    return path


def ros_environment(domain_id: int, base: dict[str, str] | None = None, profile: Path = PROFILE) -> dict[str, str]:
    """Environment for a node process: loopback-only DDS on `domain_id` (Fast DDS profile `profile`)."""
    env = dict(os.environ if base is None else base)
    env.update(
        {
            "ROS_DOMAIN_ID": str(domain_id),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
            "FASTDDS_DEFAULT_PROFILES_FILE": str(profile),
            "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
            "PYTHONUNBUFFERED": "1",
        }
    )
    env.pop("ROS_STATIC_PEERS", None)
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env
