"""Digests of what the shipped scenarios compute, so a refactor can show it changed nothing.

- in-process: every shipped scenario, shortened to SHORT (a few seconds of sim time), through the
  in-process run; a sha256 of each of its result arrays (positions, tensions, openings, ...);
- bags: a sha256 per topic over the deterministic payloads of a bag, in publish order (what the
  DDS tests record is checked against these too: tests/dds/test_graph.py).

    python tools/digests.py                  # check the in-process digests against tests/digests.json
    python tools/digests.py --update         # rewrite them from the current code (say so in the commit)
    python tools/digests.py --update-bags    # run BAG_CASES through the DDS graph, rewrite their bag digests
    python tools/digests.py --check-shipped  # every shipped scenario (shortened) through the DDS graph against
                                             # its stored bag digest (~6 min on 2 cores; not in make test)
    python tools/digests.py --update-shipped # the same runs, rewrite those digests (say so in the commit)
    python tools/digests.py --update-shipped --only 'clamping_*.yaml'   # (or --check-shipped) some of them

Exact equality, on purpose: the cores are deterministic, and "no figure changes" means bits."""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from hmr import inprocess, scenario  # noqa: E402
from hmr_runtime import topics as T  # noqa: E402

SCENARIOS = REPO / "ros_ws" / "scenarios"
DIGESTS = REPO / "tests" / "digests.json"
# Long enough to leave the start (ramps, valves opening, the clamp valves closing start), short
# enough for make test: every shipped scenario in a few seconds of CPU.
SHORT = ("duration_s=6", "summary.settle_after_s=3", "excitation.ramp_s=2")
# Topics whose payloads carry wall-clock or process facts by design: the rosout log and parameter
# events (wall-time stamps), readiness announcements (process ids). Not digested, not compared.
NON_DETERMINISTIC = {T.READY.name, T.LOCKSTEP_PROGRESS.name, "/rosout", "/parameter_events"}
# and each managed node's lifecycle transitions (wall-clock timestamps; tests/dds/test_lifecycle_graph.py)
NON_DETERMINISTIC_SUFFIX = "/transition_event"


def deterministic(topic: str) -> bool:
    """Is this topic's payload a function of the run's inputs alone (digested, compared)?"""
    return topic not in NON_DETERMINISTIC and not topic.endswith(NON_DETERMINISTIC_SUFFIX)


# One short run per system through the DDS graph (tests/dds/test_graph.py checks each bag).
BAG_CASES = {
    "standard_sway": ("standard_sway.yaml", SHORT),
    "line_tension_ideal_surge": ("line_tension_ideal_surge.yaml", SHORT),
    "closed_loop_beyond_lee_pneumatic": ("closed_loop_beyond_lee_pneumatic.yaml", SHORT),
    "line_tension_tracking_hydraulic": ("line_tension_tracking_hydraulic.yaml", SHORT),
    "clamping_base_5": ("clamping_base_5.yaml", (*SHORT, "clamping.close_start_s=1", "clamping.close_end_s=4")),
}


def run_bag(case: str, bag_dir: Path) -> None:
    """One BAG_CASES run through the graph in lockstep, recorded to bag_dir."""
    name, sets = BAG_CASES[case]
    run_scenario(name, sets, bag_dir)


def run_scenario(name: str, sets: tuple[str, ...] | list[str], bag_dir: Path) -> None:
    """A shipped scenario with --set overrides through the graph in lockstep, recorded to bag_dir."""
    import subprocess

    cmd = [
        sys.executable,
        "-m",
        "hmr.cli",
        "run",
        str(SCENARIOS / name),
        "--bag",
        str(bag_dir),
        "--overwrite",
        "--quiet",
    ]
    for x in sets:
        cmd += ["--set", x]
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError(f"{name}: hmr run exited {r.returncode}: {r.stderr[-2000:]}")


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def short_overrides(path: Path) -> list[str]:
    """SHORT, plus what a shortened run of this scenario needs to stay valid (the clamp valves close
    within it; a supervisor fault happens within it). Keys a system does not use change nothing."""
    full = scenario.load(path)
    sets = [*SHORT, "clamping.close_start_s=1", "clamping.close_end_s=4"]
    if full["supervisor.fault_at_s"] >= 0:
        sets.append("supervisor.fault_at_s=5")
    return sets


def inprocess_digest(path: Path) -> dict[str, str]:
    res = inprocess.run(scenario.load(path, short_overrides(path)))
    out = {}
    for k, v in sorted(res.__dict__.items()):
        a = np.ascontiguousarray(v, dtype=float)
        out[k] = sha(repr(a.shape).encode() + a.tobytes())
    return out


def canonical(type_name: str, data: bytes) -> bytes:
    """A payload as compared between runs (hmr_runtime.auth.canonical: the MAC zeroed)."""
    from hmr_runtime import auth

    return auth.canonical(type_name, data)


def bag_digest(bag_dir: Path) -> dict[str, str]:
    """topic -> sha256 over its payloads (canonical()) in the order they were written (one publisher per topic)."""
    from hmr.recorder.bag import read_raw

    h: dict[str, hashlib._Hash] = {}
    for m in read_raw(bag_dir):
        if deterministic(m.topic):
            data = canonical(m.type, m.data)
            h.setdefault(m.topic, hashlib.sha256()).update(len(data).to_bytes(4, "little") + data)
    return {t: d.hexdigest()[:16] for t, d in sorted(h.items())}


def all_inprocess() -> dict[str, dict[str, str]]:
    return {p.name: inprocess_digest(p) for p in sorted(SCENARIOS.glob("*.yaml"))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--update", action="store_true", help="rewrite the in-process digests in tests/digests.json")
    ap.add_argument("--update-bags", action="store_true", help="run BAG_CASES through the graph, rewrite their digests")
    ap.add_argument(
        "--update-shipped",
        action="store_true",
        help="run every shipped scenario (shortened) through the graph, rewrite their bag digests",
    )
    ap.add_argument(
        "--check-shipped",
        action="store_true",
        help="run every shipped scenario (shortened) through the graph, compare with its stored bag digest",
    )
    ap.add_argument(
        "--only",
        metavar="GLOB",
        default="*.yaml",
        help="with --check-shipped / --update-shipped: only the shipped scenarios matching GLOB (the others kept)",
    )
    a = ap.parse_args()
    stored = json.loads(DIGESTS.read_text()) if DIGESTS.exists() else {}
    chosen = sorted(p for p in SCENARIOS.glob(a.only) if p.is_file() and p.suffix == ".yaml")
    if not chosen:
        print(f"--only {a.only!r}: no shipped scenario (ros_ws/scenarios/*.yaml) matches", file=sys.stderr)
        return 2
    if a.only != "*.yaml" and not (a.check_shipped or a.update_shipped):
        print("--only goes with --check-shipped or --update-shipped", file=sys.stderr)
        return 2
    if a.check_shipped:
        import tempfile

        want = stored["bags_shipped"]["digests"]
        bad = []
        with tempfile.TemporaryDirectory() as d:
            for p in chosen:
                run_scenario(p.name, short_overrides(p), Path(d) / p.stem)
                got = bag_digest(Path(d) / p.stem)
                ok = got == want.get(p.name)
                print(f"{p.name}: {len(got)} topics, {'identical' if ok else 'DIFFERENT'}", flush=True)
                if not ok:
                    bad.append(p.name)
        print(f"{len(chosen)} of {len(want)} stored checked, {len(bad)} differing: {', '.join(bad) or 'none'}")
        return 1 if bad or len(want) != len(list(SCENARIOS.glob("*.yaml"))) else 0
    if a.update_shipped:
        import subprocess
        import tempfile

        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=REPO)
        shipped = dict(stored.get("bags_shipped", {}).get("digests", {})) if a.only != "*.yaml" else {}
        with tempfile.TemporaryDirectory() as d:
            for p in chosen:
                print(f"running {p.name} through the graph ...", flush=True)
                run_scenario(p.name, short_overrides(p), Path(d) / p.stem)
                shipped[p.name] = bag_digest(Path(d) / p.stem)
        stored["bags_shipped"] = {
            "recorded_at": f"{rev.stdout.strip() or '?'} (+ working tree), through the DDS graph with short_overrides"
            + ("" if a.only == "*.yaml" else f" ({a.only} only; the others as they were)"),
            "digests": shipped,
        }
        DIGESTS.write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n")
        print(f"written {DIGESTS.relative_to(REPO)}: {len(chosen)} of {len(shipped)} shipped bags rewritten")
        return 0
    if a.update_bags:
        import tempfile

        bags = {}
        with tempfile.TemporaryDirectory() as d:
            for case in BAG_CASES:
                print(f"running {case} through the graph ...", flush=True)
                run_bag(case, Path(d) / case)
                bags[case] = bag_digest(Path(d) / case)
        stored["bags"] = bags
        DIGESTS.write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n")
        print(f"written {DIGESTS.relative_to(REPO)}: {len(bags)} bags")
        return 0
    now = all_inprocess()
    if a.update:
        stored["inprocess"] = now
        stored["short"] = list(SHORT)
        DIGESTS.write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n")
        print(f"written {DIGESTS.relative_to(REPO)}: {len(now)} scenarios")
        return 0
    old = stored.get("inprocess", {})
    bad = [
        (n, k)
        for n in sorted(set(now) | set(old))
        for k in sorted(set(now.get(n, {})) | set(old.get(n, {})))
        if now.get(n, {}).get(k) != old.get(n, {}).get(k)
    ]
    for n, k in bad:
        print(f"differs: {n} {k}")
    print(f"{len(now)} scenarios, {len(bad)} differing digests")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
