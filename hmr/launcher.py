"""Starts a scenario's node graph, one OS process per node, watches it, stops it, summarises it.

There is no `ros2 launch` in the PyPI wheels; this is the project's own launcher. Each node runs
in its own process group (so it and anything it spawns is stopped by group id, never by name)
with stdout/stderr in <bag>/logs/<node>.log, its parameters in <bag>/params/<node>.yaml."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import yaml
from diagnostic_msgs.msg import DiagnosticStatus

from hmr_runtime import auth
from hmr_runtime.dds import LEASE_MARGIN_S, DomainLease, profile_with_lease, ros_environment
from hmr_runtime.lockstep import FAULT
from hmr_runtime.node import AUTH_PARAM, BEST_EFFORT_PARAM, DEADLINE_PARAM, DIAGNOSTICS_PARAM, peer_params
from hmr_runtime.topics import (
    DIAGNOSTICS,
    LOCKSTEP_FAULT,
    LOCKSTEP_PROGRESS,
    READY,
    RECORDER_PROGRESS,
    Topic,
    check_namespace,
)

from . import summary as summary_mod
from .graph import NodeSpec, best_effort_topics, close_barrier, expected_peers, node_specs, override_params
from .monitor import Report, RunMonitor, fault_of
from .recorder.bag import BagError, BagWriter
from .scenario import Scenario

RECORDER_MODULE = "hmr.recorder.node"
ERROR = DiagnosticStatus.ERROR  # a byte
DEADLINES_MISSED = 4  # exit code: completed, but real time not held or messages missing from the bag
_PR_SET_PDEATHSIG = 1


def _die_with(launcher_pid: int, sig: int) -> Any:
    """The preexec_fn of a node: in the child before exec, ask the kernel for signal `sig` when the
    launcher dies, however it dies, so no node outlives its run (each node has its own session,
    so a terminal's Ctrl-C does not reach it). SIGKILL, for the recorder too: a node stopped
    (SIGSTOP) or busy in a step takes no other signal (a stopped recorder would keep the bag's run
    lock); the recorder then loses at most its open chunk (`hmr bag recover` completes the bag)."""

    def preexec() -> None:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, sig)
        if os.getppid() != launcher_pid:  # the launcher died before the request was made
            os.kill(os.getpid(), sig)

    return preexec


STACKS_SHOWN = 3  # (a start-up fault shows the stacks of at most this many nodes not ready)


@dataclass
class NodeProcess:
    name: str
    popen: subprocess.Popen[Any]
    log: Path
    log_file: IO[str] | None = None

    def alive(self) -> bool:
        return self.popen.poll() is None

    def signal_group(self, sig: int) -> None:
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass

    def tail(self, n: int = 8) -> str:
        try:
            return "\n".join(self.log.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return ""


@dataclass
class RunResult:
    exit_code: int
    bag_dir: Path
    summary: dict[str, Any] | None = None
    fault: dict[str, Any] | None = None
    reason: str = ""


def graph_with_recorder(
    sc: Scenario,
    bag_dir: Path,
    specs: list[NodeSpec] | None = None,
    params: list[str] | tuple[str, ...] = (),
    foxglove_port: int = 0,
) -> tuple[list[NodeSpec], dict[str, dict[str, int]]]:
    """The scenario's nodes (or `specs`, the clock owner first: a rehearsal's) plus the recorder,
    with the clock owner's barrier and every start gate; `params`: --param NODE.KEY=VALUE overrides;
    `foxglove_port` > 0: the recorder serves the run live on it (hmr.live)."""
    specs = node_specs(sc) if specs is None else specs
    override_params(specs, params)
    owner = specs[0].name
    if sc["mode"] == "realtime":  # every node's deadline statistics (hmr_runtime.timing), recorded
        for s in specs:
            if DIAGNOSTICS not in s.publishes:
                s.publishes.append(DIAGNOSTICS)
    close_barrier(specs, (("recorder", RECORDER_PROGRESS, False),))
    publishers: dict[str, list[Any]] = {}
    for s in specs:
        for topic, tname in s.publishes:
            publishers.setdefault(topic, [tname, 0])[1] += 1
    publishers[READY[0]] = [READY[1], len(specs)]
    peers = expected_peers(specs)
    # The recorder also subscribes to everything, and the clock owner to the recorder's progress.
    peers[owner][RECORDER_PROGRESS[0]] = 1
    peers["recorder"] = {RECORDER_PROGRESS[0]: 1}
    recorder = NodeSpec(
        "recorder",
        RECORDER_MODULE,
        {
            "bag_dir": str(bag_dir),
            "topics": list(publishers),
            "topic_types": [v[0] for v in publishers.values()],
            "topic_publishers": [v[1] for v in publishers.values()],
            "compression": "zstd",
            # what a killed recorder can lose: the open chunk (BagWriter's bounds)
            "chunk_max_bytes": BagWriter.chunk_size,
            "chunk_span_s": BagWriter.chunk_span_s,
            "chunk_wall_s": BagWriter.chunk_wall_s,
            "drain_quiet_s": 0.5,
            "drain_max_s": 20.0,
            "foxglove_port": int(foxglove_port),
        },
        [RECORDER_PROGRESS],
        [Topic(t, v[0]) for t, v in publishers.items()],
        executable="recorder_node",
    )
    return specs + [recorder], peers


# What a bag takes, for the disk-space check before a run: bytes per recorded topic per exchange
# step, and a fixed part (the logs, params, schemas). Measured (2026-12-14, this recorder: 1 s
# chunks, zstd) on 60 s runs through the DDS graph, the MCAP's bytes over (steps x recorded
# topics): standard_sway 34.7 (33.6 over its full 400 s), line_tension_ideal_surge 39.2,
# clamping_base_5 37.7, closed_loop_beyond_lee_hydraulic 51.5 (pneumatic 50.6),
# line_tension_tracking_hydraulic 27.0; the directory's other files 15-40 kB. About 2x the
# largest, so a run refused is one that would not have fitted (a 400 s standard_sway: estimate
# 23 MB, bag 6.7 MB). tests/test_recorder_tail.py checks it against what the writer writes.
BAG_BYTES_PER_TOPIC_STEP = 100
BAG_BYTES_FIXED = 1 << 20


def estimate_bag_bytes(sc: Scenario) -> int:
    """About the most the run's bag directory will take (see BAG_BYTES_PER_TOPIC_STEP)."""
    specs, _ = graph_with_recorder(sc, Path("bag"))
    topics = len(specs[-1].params["topics"]) + 1  # (and the recorder's own progress)
    return BAG_BYTES_FIXED + (sc.n_steps + 1) * topics * BAG_BYTES_PER_TOPIC_STEP


DIAGNOSTICS_PERIOD_S = 1.0  # real time: each node's /diagnostics, once a wall-clock second


def write_params(
    spec: NodeSpec,
    peers: dict[str, int],
    path: Path,
    key_file: Path | None = None,
    deadline_s: float = 0.0,
    best_effort: list[str] | tuple[str, ...] = (),
    namespace: str = "/",
) -> None:
    """The node's params file; deadline_s > 0 (real time, a graph node): it publishes /diagnostics;
    best_effort: the topics its subscriptions take best effort (qos.best_effort_topics); namespace:
    the node's (its parameters are keyed by its fully qualified name, /rig1/plant, as rcl matches)."""
    params = dict(spec.params)
    if best_effort:
        params[BEST_EFFORT_PARAM] = ",".join(best_effort)
    if deadline_s > 0 and DIAGNOSTICS in spec.publishes:
        params[DIAGNOSTICS_PARAM] = DIAGNOSTICS_PERIOD_S
        params[DEADLINE_PARAM] = deadline_s
    if key_file is not None:
        params[AUTH_PARAM] = str(key_file)  # (where the secret is: the secret itself is in no parameter)
    # Reactive nodes take time from their inputs' stamps (sim time), never from a clock, so they do not
    # subscribe to /clock: one Python callback less per node per step (the 13-process graph steps 1.5x faster).
    params["use_sim_time"] = False
    params.update(peer_params(peers))
    key = spec.name if namespace == "/" else f"{namespace}/{spec.name}"
    path.write_text(yaml.safe_dump({key: {"ros__parameters": params}}, sort_keys=False))


def exit_words(rc: int | None) -> str:
    """A process's end as a person reads it: its exit code, or the signal that killed it (a
    negative returncode: a segfault, an out-of-memory kill leave no traceback in the log)."""
    if rc is not None and rc < 0:
        try:
            return f"killed by {signal.Signals(-rc).name}"
        except ValueError:
            return f"killed by signal {-rc}"
    return f"exit code {rc}"


class Launcher:
    def __init__(
        self,
        sc: Scenario,
        bag_dir: Path,
        *,
        quiet: bool = False,
        progress_stream: IO[str] = sys.stderr,
        domain_id: int | None = None,
        python: str = sys.executable,
        specs: list[NodeSpec] | None = None,
        summarise: Callable[[Path, float], dict[str, Any]] | None = None,
        command: str = "run",
        params: list[str] | tuple[str, ...] = (),
        judge: Callable[[RunResult], None] | None = None,
        foxglove_port: int = 0,
        namespace: str = "/",
    ) -> None:
        """specs: the graph, the clock owner first (default: the scenario's, hmr.graph.node_specs);
        summarise(bag_dir, wall_s): the run's summary (default: hmr.summary.compute's);
        foxglove_port > 0: serve the run live to Foxglove on 127.0.0.1:port (hmr.live);
        namespace: every node starts with `-r __ns:=namespace`, which moves all its topics
        (hmr_runtime.topics.in_namespace); the bag keeps the contract's names."""
        self.sc = sc
        self.specs = specs
        self.command = command  # (the progress header's: hmr run, hmr rehearse)
        self.params = list(params)  # --param NODE.KEY=VALUE (graph.override_params)
        self.judge = judge  # a last word on the result, after _judge (a rehearsal's divergence)
        self.foxglove_port = foxglove_port
        self.namespace = check_namespace(namespace)
        self.summarise = summarise or (
            lambda bag, wall: summary_mod.compute(bag, sc, wall_s=wall, stats_dir=bag / "stats")
        )
        self.owner = "plant"  # the clock owner's node name (specs[0])
        self.best_effort: list[str] = []
        self.bag_dir = bag_dir
        self.quiet = quiet
        self.out = progress_stream
        self.python = python
        self.lease = DomainLease(domain_id, self.namespace)
        self.hold_fds: tuple[int, ...] = ()  # descriptors every node inherits (the bag's run lock)
        self.key_file: Path | None = None  # the run's secret (hmr_runtime.auth), while it runs
        self.procs: list[NodeProcess] = []
        self.fail_safe_nodes: set[str] = set()
        self.lost: set[str] = set()
        self.monitor: RunMonitor | None = None
        self.fault: dict[str, Any] | None = None  # the stepper's fault report, if any
        self.interrupted = False
        self._decile = -1
        self.stepping_rtf: float | None = None

    # --- start -----------------------------------------------------------------------------
    def _start(self, spec: NodeSpec, peers: dict[str, int], env: dict[str, str]) -> NodeProcess:
        params = self.bag_dir / "params" / f"{spec.name}.yaml"
        realtime = self.sc["mode"] == "realtime"
        write_params(
            spec,
            peers,
            params,
            self.key_file,
            deadline_s=self.sc.dt_s if realtime else 0.0,
            best_effort=self.best_effort,
            namespace=self.namespace,
        )
        log = self.bag_dir / "logs" / f"{spec.name}.log"
        # Started the ROS way: its package's console script, ROS arguments after --ros-args.
        exe = Path(self.python).parent / spec.executable
        if not exe.is_file():
            raise FileNotFoundError(f"node {spec.name}: no console script {exe} (is its package installed?)")
        cmd = [str(exe), "--ros-args", "-r", f"__node:={spec.name}", "--params-file", str(params)]
        if self.namespace != "/":
            cmd[2:2] = ["-r", f"__ns:={self.namespace}"]
        popen: subprocess.Popen[Any]
        f = open(log, "w")
        popen = subprocess.Popen(
            cmd,
            env=env,
            stdout=f,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            stdin=subprocess.DEVNULL,
            preexec_fn=_die_with(os.getpid(), signal.SIGKILL),
            pass_fds=self.hold_fds,
        )
        return NodeProcess(spec.name, popen, log, f)

    # --- progress (the stepper's reports, hmr.monitor) ---------------------------------------
    def _take_reports(self) -> None:
        if self.monitor is None:
            return
        for r in self.monitor.take():
            if r.topic == LOCKSTEP_FAULT.name and r.level >= ERROR[0]:
                self.fault = self.fault or fault_of(r)
            if r.topic == LOCKSTEP_PROGRESS.name:
                self._show_progress(r)
            elif not self.quiet:
                kind = "FAULT" if r.level >= ERROR[0] else "FAILSAFE"
                self.out.write(f"\n  {kind} node={r.name}: {r.message}\n")

    def _show_progress(self, r: Report) -> None:
        kv = r.values
        if r.message == "started":
            if not self.quiet:
                self.out.write(f"  graph up: {float(kv['startup_s']):.2f} s to start and match every endpoint\n")
            return
        self.stepping_rtf = float(kv["rtf"])
        step, of = int(kv["step"]), int(kv["of"])
        text = (
            f"  t = {float(kv['t_s']):8.1f} / {self.sc['duration_s']:.0f} s  ({100 * step / max(of, 1):3.0f} %) "
            f" real-time factor {float(kv['rtf']):6.1f}"
        )
        if self.sc["mode"] == "realtime":
            text += f"  deadline misses {kv['misses']}"
        if self.quiet:
            return
        if self.out.isatty():
            self.out.write("\r" + text)
            if step >= of:
                self.out.write("\n")
        elif (decile := 10 * step // max(of, 1)) > self._decile:
            self._decile = decile
            self.out.write(text + "\n")
        self.out.flush()

    # --- stop ------------------------------------------------------------------------------
    def _stop(self, procs: list[NodeProcess], grace_s: float) -> None:
        for p in procs:
            if p.alive():
                p.signal_group(signal.SIGINT)
        deadline = time.monotonic() + grace_s
        for p in procs:
            while p.alive() and time.monotonic() < deadline:
                time.sleep(0.05)
            if p.alive():
                p.signal_group(signal.SIGKILL)
                p.popen.wait()
            else:
                p.signal_group(signal.SIGKILL)  # anything the node left in its group
        for p in procs:
            p.popen.wait()
            if p.log_file is not None:
                p.log_file.close()

    def stop_all(self) -> None:
        others = [p for p in self.procs if p.name != "recorder"]
        self._stop(others, 10.0)
        self._stop([p for p in self.procs if p.name == "recorder"], 60.0)

    # --- run -------------------------------------------------------------------------------
    def run(self) -> RunResult:
        for sub in ("params", "logs"):
            (self.bag_dir / sub).mkdir(parents=True, exist_ok=True)
        (self.bag_dir / "scenario.yaml").write_text(self.sc.to_yaml())
        key = self.bag_dir / auth.KEY_FILE
        key.unlink(missing_ok=True)  # (a killed launcher's)
        self.key_file = auth.create_key_file(key)
        specs, peers = graph_with_recorder(self.sc, self.bag_dir, self.specs, self.params, self.foxglove_port)
        self.owner = specs[0].name
        self.best_effort = best_effort_topics(self.sc, specs)  # (qos.best_effort_topics; auto resolved)
        self.fail_safe_nodes = {s.name for s in specs if s.fail_safe_on_loss}
        # the run's DDS profile: its participants' lease outlasts the lockstep timeout (hmr_runtime.dds)
        profile = profile_with_lease(
            self.bag_dir / "params" / "fastdds.xml", float(self.sc["lockstep.timeout_s"]) + LEASE_MARGIN_S
        )
        env = ros_environment(self.lease.domain_id, profile=profile)
        env["HMR_RUN_DIR"] = str(self.bag_dir)  # where each node writes its end-of-run counts (stats/)
        # (a node that dies of a signal - a segfault in a native library - leaves its Python stack in its log)
        env["PYTHONFAULTHANDLER"] = "1"
        if not self.quiet:
            self.out.write(
                f"hmr {self.command} {self.sc.name}: {len(specs)} processes on ROS_DOMAIN_ID {self.lease.domain_id} "
                f"({self.sc['mode']}{', namespace ' + self.namespace if self.namespace != '/' else ''}), "
                f"bag {self.bag_dir}\n"
            )
            if self.foxglove_port:
                self.out.write(f"  live view: Foxglove, open connection ws://127.0.0.1:{self.foxglove_port}\n")
        old_int = signal.getsignal(signal.SIGINT)
        old_term = signal.getsignal(signal.SIGTERM)

        def on_signal(signum: int, frame: Any) -> None:
            self.interrupted = True

        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)
        wall0 = time.monotonic()
        result: RunResult
        try:
            # Recorder first, so it is subscribed before anything is published; the start gate makes sure anyway.
            order = [specs[-1]] + specs[:-1]
            for spec in order:
                self.procs.append(self._start(spec, peers[spec.name], env))
            (self.bag_dir / "pids.json").write_text(json.dumps({p.name: p.popen.pid for p in self.procs}, indent=1))
            self.monitor = RunMonitor(
                self.lease.domain_id, profile, namespace=self.namespace, arm=tuple(s.name for s in specs)
            )
            result = self._watch()
        except BaseException as e:  # (the launcher itself failed: its last word still goes to exit.json)
            self._write_exit(None, f"the launcher failed: {type(e).__name__}: {e}", None)
            raise
        finally:
            self.stop_all()
            key.unlink(missing_ok=True)  # every node has read it at start; no one needs it now
            if self.monitor is not None and not self.monitor.close():
                self.out.write("  (the launcher's monitor node did not shut down within 10 s; left to the exit)\n")
            signal.signal(signal.SIGINT, old_int)
            signal.signal(signal.SIGTERM, old_term)
            self.lease.release()
        wall = time.monotonic() - wall0
        try:
            result.summary = self.summarise(self.bag_dir, wall)
            result.summary["stepping_real_time_factor"] = self.stepping_rtf
            if self.params:
                result.summary["param_overrides"] = self.params
            if self.namespace != "/":  # (the bag's topics are the contract's names; the run's were under it)
                result.summary["namespace"] = self.namespace
            self._judge(result)
            if self.judge is not None:
                self.judge(result)
            result.summary["exit"] = {"code": result.exit_code, "reason": result.reason, "fault": result.fault}
            (self.bag_dir / "summary.json").write_text(json.dumps(result.summary, indent=1))
        except Exception as e:  # a bag cut short may not hold enough to summarise
            if result.exit_code == 0:  # (a run that completed and cannot be summarised did not do its job)
                result.exit_code, result.reason = 1, "completed"
            result.summary = None
            result.reason += f" (no summary: {e if isinstance(e, BagError) else f'{type(e).__name__}: {e}'})"
        # (the run's last word, whether or not it could be summarised: a run stopped at start-up too)
        self._write_exit(result.exit_code, result.reason, result.fault)
        return result

    def _write_exit(self, code: int | None, reason: str, fault: dict[str, Any] | None) -> None:
        (self.bag_dir / "exit.json").write_text(json.dumps({"code": code, "reason": reason, "fault": fault}, indent=1))

    def _judge(self, result: RunResult) -> None:
        """A run that completed but did not hold real time, or whose bag misses what was published,
        did not do what it claims: exit DEADLINES_MISSED, the reason saying what and why."""
        s = result.summary
        if result.exit_code != 0 or s is None:
            return
        problems = []
        rt = s.get("realtime")
        if rt is not None and rt.get("held") is False:
            problems.append("real time not held: " + summary_mod.realtime_text(rt))
        rec = s["recording"]
        if rec["dropped"]:
            problems.append(f"recording incomplete: dropped {rec['dropped']} ({rec['dropped_why']})")
        if problems:
            result.exit_code = DEADLINES_MISSED
            result.reason = "; ".join(problems)

    def _stacks_of(self, names: list[str]) -> str:
        """The log tails of nodes that never became ready, each with its Python stacks (SIGUSR1,
        hmr_runtime.node.install_stop_handlers) and the endpoints it last said it waits for."""
        procs = [p for p in self.procs if p.name in names and p.alive()][:STACKS_SHOWN]
        for p in procs:
            try:
                os.kill(p.popen.pid, signal.SIGUSR1)
            except ProcessLookupError:
                pass
        if procs:
            time.sleep(1.0)  # (the dump is written by the node's own signal handler)
        more = len(names) - len(procs)
        return "".join(f"\nlast lines of {p.log} (stacks on SIGUSR1):\n{p.tail(40)}" for p in procs) + (
            f"\n(and {more} more not ready: logs in {self.bag_dir / 'logs'})" if more > 0 and procs else ""
        )

    def _watch(self) -> RunResult:
        plant = next(p for p in self.procs if p.name == self.owner)  # (the clock owner)
        while True:
            self._take_reports()
            refused = self.monitor.armer.poll() if self.monitor is not None else None
            if refused is not None:
                node = refused.split()[0]
                proc = next((p for p in self.procs if p.name == node), None)
                return RunResult(
                    1,
                    self.bag_dir,
                    fault={"node": node, "reason": refused},
                    reason=refused + (f"; last lines of {proc.log}:\n{proc.tail()}" if proc else ""),
                )
            if self.interrupted:
                return RunResult(130, self.bag_dir, reason="interrupted (Ctrl-C): graph stopped, bag finalised")
            for p in self.procs:
                if p is plant or p.alive() or p.name in self.lost:
                    continue
                if p.name in self.fail_safe_nodes:
                    self.lost.add(p.name)
                    if not self.quiet:
                        self.out.write(
                            f"\n  node {p.name} died ({exit_words(p.popen.returncode)}): a designed fail-safe, the run "
                            "goes on (the stepper reports what closes)\n"
                        )
                    continue
                return RunResult(
                    1,
                    self.bag_dir,
                    fault={"node": p.name, "exit_code": p.popen.returncode},
                    reason=f"node {p.name} died ({exit_words(p.popen.returncode)}); last lines of {p.log}:\n{p.tail()}",
                )
            rc = plant.popen.poll()
            if rc is not None:
                # The plant waits for its readers' acknowledgements before it exits (GraphNode.flush):
                # its last reports are here or on their way.
                end = time.monotonic() + (2.0 if rc == FAULT else 0.2)
                while time.monotonic() < end and not (rc == FAULT and self.fault):
                    time.sleep(0.05)
                    self._take_reports()
                self._take_reports()
                if rc == 0:
                    return RunResult(0, self.bag_dir, reason="completed")
                if self.fault is not None:
                    fault = self.fault
                    return RunResult(
                        1,
                        self.bag_dir,
                        fault=fault,
                        reason=f"node {fault['node']} "
                        + ("stopped answering" if "topic" in fault else "faulted")
                        + f": {fault['reason']}"
                        + self._stacks_of(fault.get("waiting_for", []) if "start-up" in fault["reason"] else []),
                    )
                return RunResult(
                    1,
                    self.bag_dir,
                    fault={"node": self.owner, "exit_code": rc},
                    reason=f"node {self.owner} died ({exit_words(rc)}); last lines of {plant.log}:\n{plant.tail()}",
                )
            time.sleep(0.05)
