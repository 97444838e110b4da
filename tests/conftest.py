"""Shared fixtures. DDS tests start real node processes; every one of them is stopped at the end
of its test, by process group id, even when the test fails."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "ros_ws" / "scenarios"
HMR = [sys.executable, "-m", "hmr.cli"]


def _ours(pid: int, bag: Path) -> bool:
    """Is pid a node of the run in `bag`? (Its command line names that run's params file.)"""
    try:
        return str(bag) in Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return False


class Runs:
    """Starts `hmr run` subprocesses; cleanup() stops them and any node they left behind."""

    def __init__(self, tmp_path: Path) -> None:
        self.tmp = tmp_path
        self.procs: list[tuple[subprocess.Popen, Path]] = []

    def start(
        self, scenario: str, *sets: str, name: str = "bag", extra: tuple[str, ...] = ()
    ) -> tuple[subprocess.Popen, Path]:
        bag = self.tmp / name
        cmd = HMR + ["run", str(SCENARIOS / scenario), "--bag", str(bag), "--overwrite", *extra]
        for s in sets:
            cmd += ["--set", s]
        p = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, start_new_session=True
        )
        self.procs.append((p, bag))
        return p, bag

    def run(self, scenario: str, *sets: str, name: str = "bag", timeout: float = 600, extra: tuple[str, ...] = ()):
        p, bag = self.start(scenario, *sets, name=name, extra=extra)
        out, err = p.communicate(timeout=timeout)
        return p.returncode, out, err, bag

    def rehearse(self, recorded: Path, *sets: str, name: str = "rehearsal", timeout: float = 600, mode="lockstep"):
        """`hmr rehearse recorded --bag <tmp>/name`: (exit code, stdout, stderr, bag, summary or None)."""
        bag = self.tmp / name
        cmd = HMR + ["rehearse", str(recorded), "--bag", str(bag), "--overwrite", "--mode", mode]
        for s in sets:
            cmd += ["--set", s]
        p = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, start_new_session=True
        )
        self.procs.append((p, bag))
        out, err = p.communicate(timeout=timeout)
        summary = bag / "summary.json"
        return p.returncode, out, err, bag, json.loads(summary.read_text()) if summary.is_file() else None

    def cleanup(self) -> None:
        for p, bag in self.procs:
            if p.poll() is None:
                stop_group(p)
            pids = bag / "pids.json"
            if pids.is_file():
                for pid in json.loads(pids.read_text()).values():
                    if _ours(pid, bag):
                        try:
                            os.killpg(pid, signal.SIGKILL)
                        except ProcessLookupError:
                            pass


@pytest.fixture
def runs(tmp_path):
    r = Runs(tmp_path)
    try:
        yield r
    finally:
        r.cleanup()


def stop_group(p: subprocess.Popen, grace_s: float = 30) -> None:
    """Stop a process started in a session of its own, and its group: SIGINT, SIGKILL after grace_s."""
    os.killpg(p.pid, signal.SIGINT)
    try:
        p.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()


def stepping(bag: Path) -> bool:
    """Has the plant of the run in `bag` reported a step (its log's first PROGRESS line)?"""
    log = bag / "logs" / "plant.log"
    return log.is_file() and "PROGRESS" in log.read_text()


def wait_stepping(p: subprocess.Popen, bag: Path, timeout: float = 120) -> None:
    """Wait for the run `p` (recording to `bag`) to step; a run that ends first fails at once with
    what it said (its exit code, exit.json, the end of its stderr) - not a timeout that hides it -
    and one that never steps with the end of its plant's log."""
    t0 = time.monotonic()
    while not stepping(bag):
        if p.poll() is not None:
            out, err = p.communicate()
            exit_json = bag / "exit.json"
            said = exit_json.read_text() if exit_json.is_file() else "(no exit.json)"
            raise AssertionError(f"the run ended before it stepped: exit {p.returncode}\n{said}\n{err[-3000:]}")
        if time.monotonic() - t0 > timeout:
            log = bag / "logs" / "plant.log"
            tail = log.read_text()[-2000:] if log.is_file() else "(no plant log)"
            raise AssertionError(f"timed out after {timeout} s waiting for the run to step; plant log:\n{tail}")
        time.sleep(0.1)


def pause(bag: Path, node: str, seconds: float) -> None:
    """SIGSTOP node `node` of the run in `bag` for `seconds`, then SIGCONT it (whatever happens)."""
    pid = json.loads((bag / "pids.json").read_text())[node]
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        os.kill(pid, signal.SIGCONT)


def wait_for(predicate, timeout: float, what: str, run: subprocess.Popen | None = None) -> None:
    """Wait for predicate; with run (a process it depends on): fail at once, with its stderr's end,
    if the run ends first (not a timeout that hides why)."""
    t0 = time.monotonic()
    while not predicate():
        if run is not None and run.poll() is not None:
            _, err = run.communicate()
            raise AssertionError(f"the run ended (exit {run.returncode}) before {what}:\n{err[-3000:]}")
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


def supervisor_states(sent) -> dict[int, tuple[str, str]]:
    """stamp (ns) -> (state, message) of each /supervisor/status of a run (inprocess.run_graph)."""
    from hmr_runtime import topics as T
    from hmr_runtime.node import stamp_ns

    out = {}
    for m in sent[T.SUPERVISOR_STATUS.name]:
        st = m.status[0]
        out[stamp_ns(m.header.stamp)] = (dict((kv.key, kv.value) for kv in st.values)["state"], st.message)
    return out


def first_state(states: dict[int, tuple[str, str]], state: str, containing: str = "") -> int:
    """The first stamp (ns) in `state` whose message contains `containing`."""
    return min(ns for ns, (s, msg) in states.items() if s == state and containing in msg)
