"""The lockstep stepper: the clock owner's side of the lockstep protocol, apart from what it steps.

Each step k the owner publishes its state stamped k * dt; the stepper then waits until every node
of the barrier has answered step k (a message stamped >= k * dt on its answer topic), and the owner
advances to k + 1. Around it: the start gate (every node's /hmr/ready before step 0), a wall-clock
timeout per step that names the node that did not answer, designed fail-safe losses (a node whose
publisher leaves the graph drops out of the barrier; the owner's `on_lost` applies its fail-safe
input), and reports on topics - /hmr/lockstep/progress (step, sim time, real-time factor) and
/hmr/lockstep/fault (latched: a fault that stops the run, ERROR; a fail-safe loss, WARN) - which the
launcher subscribes to and the recorder records. A human-readable line of each goes to stdout (the
node's log), for people; the launcher and the tests read the topics.

The owner is the plant node in simulation; a hardware stand-in that publishes measured states takes
the same stepper and keeps the clock, the barrier and the reports."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock

from . import auth, timing
from .node import STOP, GraphNode, make_executor, message_type, stamp_ns
from .timing import ChainTiming
from .topics import DIAGNOSTICS, LATCHED_QOS, LOCKSTEP_FAULT, LOCKSTEP_PROGRESS

STOPPED = 130  # exit code: stopped by a signal
FAULT_ACK_S = 2  # how long a fault report waits for its readers' acknowledgement
FAULT = 3  # exit code: a node did not answer (or the owner's state went bad)


@dataclass(frozen=True)
class Answer:
    """One entry of the barrier: node `node` answers each step on `topic` (type `type`)."""

    node: str
    topic: str
    type: str
    fail_safe_on_loss: bool = False


class StepOverrun(Exception):
    """Raised (by SIGALRM) in the owner's step when it has run past its budget."""


PROCESS_CHECK_S = 0.25  # how often (wall) the stepper looks at the fail-safe nodes' processes


def values(status: DiagnosticStatus) -> dict[str, str]:
    """The key/value pairs of a progress or fault report."""
    return {kv.key: kv.value for kv in status.values}


def report(level: bytes, name: str, message: str, **kv: Any) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id="lockstep",
        values=[KeyValue(key=k, value=str(v)) for k, v in kv.items()],
    )


class Lockstep:
    """The barrier, start gate, timeouts, fail-safe losses and reports of one clock owner (`node`)."""

    def __init__(
        self,
        node: GraphNode,
        barrier: list[Answer],
        ready_nodes: list[str],
        *,
        step_timeout_s: float,
        startup_timeout_s: float,
        dt_s: float,
        step_budget_s: float = 0.0,
        executor: Any = None,
    ) -> None:
        self.node = node
        self.barrier = list(barrier)
        self.want_ready = set(ready_nodes)
        self.step_timeout_s = step_timeout_s
        self.startup_timeout_s = startup_timeout_s
        self.dt_s = dt_s
        self.step_budget_s = step_budget_s  # wall time the owner's own step may take (0: unbounded)
        self._alarm_installed = False
        self.answers: dict[str, int] = {}  # topic -> stamp (ns) of the latest answer
        # The step the owner has published last (ns): an answer stamped later is for a step that has
        # not happened - a forgery or a broken node - and is rejected: it neither counts for the
        # barrier nor reaches the owner's handler.
        self.now_ns = -1
        self.rejected: dict[str, int] = {}  # topic -> answers rejected (stamped in the future)
        self.lost: set[str] = set()
        # real-time mode: inputs not in by their step's deadline, steps with any such input or at
        # whose deadline the owner itself was already late (its step and publish took too long)
        self.deadline_misses = 0
        self.missed_steps = 0
        self.overruns = 0
        self.steps_run = 0
        # real-time mode: every barrier node's answer latency (hmr_runtime.timing), on /diagnostics;
        # input_topics: the answers that are the owner's inputs (its valves), set by the owner
        self.chain: ChainTiming | None = None
        self._diag_seq = 0  # (the sequence number of its signed per-node statuses)
        self.input_topics: set[str] = set()
        # Who has announced itself (/hmr/ready), and the process of each on this host: a fail-safe
        # node whose process has ended is lost at once, not after its DDS lease (which outlasts the
        # step timeout, so that a paused node is not lost: hmr_runtime.dds)
        self.peers = node.watch_peer_processes()
        self.ready_from = self.peers.ready
        self._next_process_check = 0.0
        # the owner's fail-safe for a lost node's input; returns what it did, for the report
        self.on_lost: Callable[[Answer], str] = lambda lost: "it leaves the barrier"
        self._handlers: dict[str, Callable[[Any], None]] = {}
        self.echo: Callable[[str], None] = lambda line: print(line, flush=True)  # the human-readable lines
        node.publisher(LOCKSTEP_PROGRESS.name, DiagnosticStatus, LATCHED_QOS)
        node.publisher(LOCKSTEP_FAULT.name, DiagnosticStatus, LATCHED_QOS)
        for a in self.barrier:
            node.subscription(a.topic, message_type(a.type), self._answer_cb(a.topic, message_type(a.type)))
        self.executor = executor if executor is not None else make_executor()  # tests pass a fake one
        self.executor.add_node(node)
        self._wall0 = time.monotonic()
        self._last_report = 0.0

    # --- inputs ----------------------------------------------------------------------------
    def handle(self, topic: str, handler: Callable[[Any], None]) -> None:
        """Also pass each answer on `topic` to `handler` (the owner's use of its content)."""
        self._handlers[topic] = handler

    def _answer_cb(self, topic: str, cls: type) -> Callable[[Any], None]:
        def stamp(msg: Any) -> Time:
            return msg.clock if cls is Clock else msg.header.stamp

        def cb(msg: Any) -> None:
            ns = stamp_ns(stamp(msg))
            if ns > self.now_ns:
                self.reject(topic, f"stamped {ns / 1e9:.3f} s, after the current step ({self.now_ns / 1e9:.3f} s)")
                return
            if self.chain is not None and ns > self.answers.get(topic, -1):
                self.chain.answered(topic, int(round(ns / 1e9 / self.dt_s)), time.monotonic())
            self.answers[topic] = max(ns, self.answers.get(topic, -1))
            handler = self._handlers.get(topic)
            if handler is not None:
                handler(msg)

        return cb

    def reject(self, topic: str, why: str) -> None:
        """Count a rejected input on topic; its first rejection is reported (WARN on the fault topic)."""
        n = self.rejected.get(topic, 0) + 1
        self.rejected[topic] = n
        if n == 1:
            msg = f"rejected a message on {topic}: {why} (every rejection is counted in the run's summary)"
            self.node.publish(
                LOCKSTEP_FAULT.name, report(DiagnosticStatus.WARN, self.node.get_name(), msg, topic=topic)
            )
            self.echo(f"REJECTED {topic}: {why}")

    # --- reports ---------------------------------------------------------------------------
    def fault(self, reason: str, node: str, **extra: Any) -> int:
        """Report a fault that stops the run (latched, so a late listener still gets it), and wait
        (bounded, on its own budget) until every reader has it: the owner exits right after, and a
        hung node holding up the other topics must not cost the report."""
        self.node.publish(LOCKSTEP_FAULT.name, report(DiagnosticStatus.ERROR, node, reason, **extra))
        self.echo(f"FAULT node={node}: {reason}")
        self.node._pubs[LOCKSTEP_FAULT.name].wait_for_all_acked(Duration(seconds=FAULT_ACK_S))
        return FAULT

    def progress(self, k: int, n: int, state: str = "running", *, force: bool = False) -> None:
        """At most once a wall-clock second (and whenever forced): step k of n."""
        now = time.monotonic()
        if not force and now - self._last_report < 1.0:
            return
        self._last_report = now
        sim = k * self.dt_s
        rtf = sim / max(now - self._wall0, 1e-9)
        kv = {
            "step": k,
            "of": n,
            "t_s": f"{sim:.3f}",
            "rtf": f"{rtf:.3f}",
            "misses": self.deadline_misses,
            "missed_steps": self.missed_steps,
        }
        self.node.publish(LOCKSTEP_PROGRESS.name, report(DiagnosticStatus.OK, "lockstep", state, **kv))
        self.echo(f"PROGRESS step={k} of={n} t_s={sim:.2f} rtf={rtf:.2f} misses={self.deadline_misses}")

    def realtime_stats(self) -> dict[str, Any]:
        """What real-time mode missed, and every node's latency (the owner's end-of-run stats; the
        summary judges them)."""
        return {
            "steps": self.steps_run,
            "missed_steps": self.missed_steps,
            "late_inputs": self.deadline_misses,
            "overruns": self.overruns,
            **(self.chain.stats() if self.chain is not None else {}),
        }

    def _diagnostics(self) -> list[DiagnosticStatus]:
        """The stepper's part of the owner's /diagnostics: the steps' deadlines, each node's latency."""
        assert self.chain is not None
        name = self.node.get_name()
        missed = self.missed_steps
        overall = timing.status(
            timing.WARN if missed else timing.OK,
            f"{name}: lockstep",
            f"{missed} steps missed their deadline" if missed else "every step within its deadline",
            {
                "steps": self.steps_run,
                "missed_steps": missed,
                "late_inputs": self.deadline_misses,
                "overruns": self.overruns,
                "period_ms": round(self.dt_s * 1e3, 3),
            },
        )
        nodes = self.chain.statuses(name, self.lost, time.monotonic())
        key = self.node.run_key
        if key is not None:  # (signed: the supervisors act on them - a forged "silent" would trip them)
            self._diag_seq += 1
            nodes = [auth.sign_status(key, DIAGNOSTICS.name, st, self._diag_seq) for st in nodes]
        return [overall, *nodes]

    # --- the protocol ----------------------------------------------------------------------
    def wait_ready(self) -> int | None:
        """Spin until the owner's own gate and every ready_nodes' /hmr/ready; None, or an exit code."""
        t0 = time.monotonic()

        def all_ready() -> bool:
            return self.node.ready and self.want_ready <= self.ready_from

        while not all_ready():
            if STOP.is_set():
                return STOPPED
            self.executor.spin_once(timeout_sec=0.05)
            if not all_ready() and time.monotonic() - t0 > self.startup_timeout_s:  # (as of after the spin)
                missing = sorted(self.want_ready - self.ready_from) + (
                    [] if self.node.ready else [self.node.get_name()]
                )
                short = {t: f"{a}/{b}" for t, (a, b) in self.node.unmatched().items()}
                return self.fault(
                    f"start-up: no ready from {', '.join(missing)} within {self.startup_timeout_s:g} s"
                    + (f"; {self.node.get_name()} endpoints short of peers: {short}" if short else ""),
                    missing[0] if missing else self.node.get_name(),
                    waiting_for=",".join(missing),
                )
        startup = time.monotonic() - t0
        self._wall0 = time.monotonic()
        self.node.publish(
            LOCKSTEP_PROGRESS.name,
            report(
                DiagnosticStatus.OK, "lockstep", "started", nodes=len(self.want_ready) + 1, startup_s=f"{startup:.3f}"
            ),
        )
        self.echo(f"START nodes={len(self.want_ready) + 1} startup_s={startup:.2f}")
        return None

    def drop_lost(self, k: int, t_ns: int | None = None) -> None:
        """Drop every fail-safe node whose publisher has left the graph or whose process on this
        host has ended (and, with t_ns, that has not answered step k yet): the owner's on_lost
        applies its fail-safe."""
        now = time.monotonic()
        look = now >= self._next_process_check
        if look:
            self._next_process_check = now + PROCESS_CHECK_S
        for a in list(self.barrier):
            if a.fail_safe_on_loss and (t_ns is None or self.answers.get(a.topic, -1) < t_ns):
                if self.node._subs[a.topic].get_publisher_count() == 0 or (look and self.peers.gone(a.node)):
                    self._lose(a, k)

    def wait_step(self, k: int, t_ns: int) -> int | None:
        """Spin until every barrier node has answered step k (stamp t_ns); None, or an exit code."""
        t_start = time.monotonic()
        self.now_ns = max(self.now_ns, t_ns)
        while True:
            self.drop_lost(k, t_ns)
            missing = [a for a in self.barrier if self.answers.get(a.topic, -1) < t_ns]
            if not missing:
                return None
            if STOP.is_set():
                self.echo(f"STOPPED at step {k} (signal)")
                return STOPPED
            self.executor.spin_once(timeout_sec=0.5)
            if time.monotonic() - t_start > self.step_timeout_s:
                # name who is still missing after the last spin, not before it (or was lost in it)
                self.drop_lost(k, t_ns)
                missing = [a for a in self.barrier if self.answers.get(a.topic, -1) < t_ns]
                if not missing:
                    return None
                first = missing[0]
                return self.fault(
                    f"no answer on {first.topic} for step {k} (t = {t_ns / 1e9:.3f} s) within "
                    f"{self.step_timeout_s:g} s wall"
                    + (f"; also waiting for {', '.join(m.node for m in missing[1:])}" if len(missing) > 1 else ""),
                    first.node,
                    step=k,
                    t_s=t_ns / 1e9,
                    topic=first.topic,
                    waiting_for=",".join(m.node for m in missing),
                )

    def _lose(self, a: Answer, k: int) -> None:
        self.barrier = [b for b in self.barrier if b.node != a.node]
        self.lost.add(a.node)
        what = self.on_lost(a)
        msg = f"lost at step {k}: publisher on {a.topic} gone; {what}"
        self.node.publish(LOCKSTEP_FAULT.name, report(DiagnosticStatus.WARN, a.node, msg, step=k, topic=a.topic))
        self.echo(f"FAILSAFE node={a.node} {msg}")

    @contextmanager
    def _budget(self) -> Iterator[None]:
        """Bound the owner's own step to step_budget_s of wall time: past it, SIGALRM raises
        StepOverrun inside the step (in the main thread of a node process; an in-memory graph has
        no budget). Python code only: a call hung inside C returns before the exception can be
        raised; and the wall time counts while the owner is paused (SIGSTOP) in its step."""
        budget = self.step_budget_s
        if budget <= 0 or threading.current_thread() is not threading.main_thread():
            yield
            return
        if not self._alarm_installed:  # once: the owner's process keeps SIGALRM for this watchdog

            def overrun(signum: int, frame: Any) -> None:
                raise StepOverrun()

            signal.signal(signal.SIGALRM, overrun)
            self._alarm_installed = True
        signal.setitimer(signal.ITIMER_REAL, budget)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)

    def spin_until(self, deadline: float) -> None:
        """Take messages until the wall-clock deadline (real-time mode)."""
        while (rem := deadline - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=rem)

    def run(
        self,
        n: int,
        realtime: bool,
        publish_state: Callable[[int], None],
        advance: Callable[[int, int], str | None],
        late: Callable[[int], int] = lambda t_ns: 0,
    ) -> int:
        """The whole run: the start gate, then steps 0..n. publish_state(t_ns) publishes the owner's
        state of a step; advance(k, t_ns) moves it to step k + 1 (a returned text is a fault of the
        owner); late(t_ns) counts the inputs of step t_ns that have not arrived (real-time mode)."""
        code = self.wait_ready()
        if code is not None:
            return code
        dt_ns = int(round(self.dt_s * 1e9))
        name = self.node.get_name()
        if realtime:
            self.chain = ChainTiming(self.dt_s, {a.topic: a.node for a in self.barrier}, self.input_topics)
            self.node.diagnostic_sources.append(self._diagnostics)
        for k in range(n + 1):
            t_ns = k * dt_ns
            self.now_ns = t_ns
            publish_state(t_ns)
            if self.chain is not None:  # (its latency from when the state is out: after the owner's publishing)
                self.chain.published(k, time.monotonic())
            if realtime:
                if k == n:
                    break
                deadline = self._wall0 + (k + 1) * self.dt_s
                overrun = time.monotonic() > deadline  # the owner is behind before it waits at all
                self.spin_until(deadline)
                if STOP.is_set():
                    self.echo(f"STOPPED at step {k} (signal)")
                    return STOPPED
                self.drop_lost(k)  # real time too: a lost valve driver's valve closes
                if self.chain is not None and self.chain.worse(time.monotonic()):
                    self.node.publish_diagnostics()  # (a node late or silent: said now, not at the next second)
                n_late = late(t_ns)
                self.deadline_misses += n_late
                self.overruns += overrun
                self.missed_steps += overrun or n_late > 0
                self.steps_run = k + 1
            else:
                code = self.wait_step(k, t_ns)
                if code is not None:
                    return code
                if k == n:
                    break
            try:
                with self._budget():
                    bad = advance(k, t_ns)
            except StepOverrun:
                bad = (
                    f"step {k} (t = {t_ns / 1e9:.3f} s) of {name} took longer than its budget of "
                    f"{self.step_budget_s:g} s wall (lockstep.step_budget_s)"
                )
            if bad is not None:
                return self.fault(bad, name, step=k)
            self.progress(k + 1, n)
        if realtime:  # let the last answers arrive before declaring the run done
            self.spin_until(time.monotonic() + 0.5)
        self.progress(n, n, "done", force=True)
        self.echo("DONE" + (f" deadline_misses={self.deadline_misses}" if realtime else ""))
        return 0
