"""The launcher's ear on its run: a ROS node in the launcher's own process, on the run's domain,
that takes the lockstep stepper's reports (/hmr/lockstep/progress, /hmr/lockstep/fault; see
hmr_runtime.lockstep). It is not part of the graph's start gate; both topics are latched, so a
report published before it matched is still delivered."""

from __future__ import annotations

import os
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from hmr_runtime.dds import PROFILE, ros_environment
from hmr_runtime.lockstep import values
from hmr_runtime.topics import LATCHED_QOS, LOCKSTEP_FAULT, LOCKSTEP_PROGRESS, in_namespace

ENV_KEYS = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_DEFAULT_PROFILES_FILE", "RMW_IMPLEMENTATION")
ENV_DROPPED = ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY")


@dataclass(frozen=True)
class Report:
    topic: str  # LOCKSTEP_PROGRESS.name or LOCKSTEP_FAULT.name
    level: int  # DiagnosticStatus level (OK, WARN, ERROR)
    name: str  # progress: 'lockstep'; fault: the node
    message: str  # progress: started / running / done; fault: the reason
    values: dict[str, str]


class RunMonitor:
    def __init__(
        self, domain_id: int, profile: Path = PROFILE, namespace: str = "/", arm: tuple[str, ...] = ()
    ) -> None:
        # This process's DDS participant keeps to the run's loopback profile, like the nodes' (the
        # profile and RMW are read from the environment when the participant is created); the
        # domain is passed to rclpy.init. The environment is restored in close().
        wanted = ros_environment(domain_id, profile=profile)
        self._saved_env = {k: os.environ.get(k) for k in (*ENV_KEYS, *ENV_DROPPED)}
        for k in ENV_KEYS:
            os.environ[k] = wanted[k]
        for k in ENV_DROPPED:
            os.environ.pop(k, None)
        self.reports: queue.Queue[Report] = queue.Queue()
        self.context = rclpy.Context()
        self._stop = threading.Event()
        self._down = threading.Event()  # the node torn down (in the spin thread)
        try:
            rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
            self.node = rclpy.create_node(
                "hmr_launcher", namespace=namespace, context=self.context, start_parameter_services=False
            )
            for topic in (LOCKSTEP_PROGRESS.name, LOCKSTEP_FAULT.name):
                self.node.create_subscription(
                    DiagnosticStatus, in_namespace(topic), lambda m, t=topic: self._put(t, m), LATCHED_QOS
                )
            # The launcher arms the managed nodes (hmr_runtime.lifecycle): a change_state client for
            # each node of the run (those that serve none are not managed, and are never called).
            self.armer = Armer(self.node, arm, namespace)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        except Exception:
            rclpy.try_shutdown(context=self.context)
            self._restore_env()
            raise
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _put(self, topic: str, m: DiagnosticStatus) -> None:
        level = m.level if isinstance(m.level, int) else int.from_bytes(m.level, "little")
        self.reports.put(Report(topic, level, m.name, m.message, values(m)))

    def _spin(self) -> None:
        """Spins until close(), then tears the node down in this same thread: the executor's wait
        holds the node's entities between spins, and destroying them from another thread waits
        for that (rclpy's destroy_when_not_in_use) - a launcher once hung there for good."""
        try:
            while not self._stop.is_set() and self.context.ok():
                self.executor.spin_once(timeout_sec=0.1)
        finally:
            self.executor.remove_node(self.node)
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            self._down.set()

    def take(self) -> list[Report]:
        out: list[Report] = []
        try:
            while True:
                out.append(self.reports.get_nowait())
        except queue.Empty:
            return out

    def _restore_env(self) -> None:
        for k, v in self._saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v

    def close(self, timeout_s: float = 10.0) -> bool:
        """Stop spinning and tear down; bounded: a teardown that does not finish within timeout_s
        is left to the process's exit (the daemon thread), the context with it. True if clean."""
        self._stop.set()
        self._thread.join(timeout=timeout_s)
        clean = self._down.is_set()
        if clean:
            rclpy.try_shutdown(context=self.context)
        self._restore_env()
        return clean


ARM_RETRY_S = 2.0  # (wall: a transition's or a state query's answer not in by then is asked again)
ARM_NEXT = {"unconfigured": "configure", "inactive": "activate"}  # state -> the transition toward active
ARM_GOAL = {"configure": "inactive", "activate": "active"}


class Armer:
    """Configures then activates every managed node of the run, as ros2_control's controller
    manager or nav2's lifecycle manager do: poll() from the launcher's loop sends each node the
    transition its state needs, once its ~/change_state service is up, and says which node refused
    one. An answer not in within ARM_RETRY_S is asked again, by ~/get_state first: a ROS 2 service
    can take a request before its reply has matched the client (Fast DDS then drops the reply,
    "failed to send response (timeout)"), and the transition may have happened all the same. A
    refusal counts only once get_state confirms the node is not where the transition leads."""

    def __init__(self, node: Any, names: tuple[str, ...], namespace: str) -> None:
        from lifecycle_msgs.srv import ChangeState, GetState

        self._change_req, self._get_req = ChangeState.Request, GetState.Request
        prefix = "" if namespace == "/" else namespace.rstrip("/")
        self.change = {n: node.create_client(ChangeState, f"{prefix}/{n}/change_state") for n in names}
        self.get = {n: node.create_client(GetState, f"{prefix}/{n}/get_state") for n in names}
        self.state: dict[str, str | None] = {n: "unconfigured" for n in names}  # last known; None: ask
        self.pending: dict[str, tuple[str, Any, float]] = {}  # node -> (transition label or "", future, sent at)
        self.refused: dict[str, tuple[str, str | None]] = {}  # node -> (transition refused, from state)
        self.armed: list[str] = []
        self.retries = 0

    def poll(self) -> str | None:
        """Advance every node's arming one step; None, or why one node cannot be armed."""
        now = time.monotonic()
        for n in self.change:
            if n in self.armed:
                continue
            p = self.pending.get(n)
            if p is not None:
                label, fut, t0 = p
                if fut.done():
                    del self.pending[n]
                    why = self._answer(n, label, fut.result())
                    if why is not None:
                        return why
                elif now - t0 > ARM_RETRY_S:
                    (self.change if label else self.get)[n].remove_pending_request(fut)
                    del self.pending[n]
                    self.state[n] = None  # (ask where it is now)
                    self.retries += 1
                continue
            st = self.state[n]
            if st is None:
                if self.get[n].service_is_ready():
                    self.pending[n] = ("", self.get[n].call_async(self._get_req()), now)
            elif self.change[n].service_is_ready():
                req = self._change_req()
                req.transition.label = ARM_NEXT[st]
                self.pending[n] = (req.transition.label, self.change[n].call_async(req), now)
        return None

    def _answer(self, n: str, label: str, r: Any) -> str | None:
        if not label:  # a state query's answer
            now = r.current_state.label if r is not None else None
            if now == "active":
                self.armed.append(n)
                return None
            if n in self.refused:
                what, was = self.refused.pop(n)
                if now != ARM_GOAL[what]:  # (stayed, or - an error in it - went to unconfigured)
                    return f"{n} refused the lifecycle transition {what!r} (from {was!r}; its state now {now!r})"
            if now not in ARM_NEXT:
                return f"{n} cannot be armed from its lifecycle state {now!r}"
            self.state[n] = now
            return None
        if r is not None and r.success:
            self.state[n] = ARM_GOAL[label]
            if self.state[n] == "active":
                self.armed.append(n)
            return None
        self.refused[n] = (label, self.state[n])  # (confirmed by a state query first)
        self.state[n] = None
        return None


def fault_of(r: Report) -> dict[str, Any]:
    """A fault report as the run result's fault: node, reason and the stepper's details, typed
    again (step: int, t_s: float, waiting_for: a list of nodes, the rest text)."""
    out: dict[str, Any] = {"node": r.name, "reason": r.message}
    for k, v in r.values.items():
        if k == "step":
            out[k] = int(v)
        elif k == "t_s":
            out[k] = float(v)
        elif k == "waiting_for":
            out[k] = [n for n in v.split(",") if n]
        else:
            out[k] = v
    return out
