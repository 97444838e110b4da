"""Lifecycle arming over DDS (issue 11 item 2): the launcher configures and activates every managed
node through its standard ~/change_state service before the start gate opens (each node's two
transitions on its ~/transition_event, recorded); `ros2 lifecycle`'s services answer as on any
managed node; a valve driver deactivated mid-run refuses its commands from then on and is driven
closed - it holds its cylinder - while the run goes on. (The state machine and each node's safe
output without DDS: tests/test_lifecycle.py; a lost driver's valve closed by the plant:
tests/dds/test_dds_watchdogs.py.)"""

from __future__ import annotations

import time

import pytest
import rclpy
from conftest import wait_for
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from hmr.recorder.bag import read_raw
from hmr_runtime import topics as T
from hmr_runtime.dds import DomainLease, ros_environment
from hmr_runtime.node import message_type, stamp_ns

pytestmark = pytest.mark.dds
MANAGED = [
    "estimator",
    "allocator",
    "supervisor",
    *(f"{kind}_{a}" for kind in ("actuator", "valve") for a in ("front_1", "front_2", "aft_1", "aft_2")),
]


def call_once(ex, client, req, timeout_s=10.0):
    """One request; its answer, or None. (A ROS 2 service can take a request before its reply has
    matched the client, and Fast DDS then drops the reply: seen in a fresh-clone CI run - the
    launcher's Armer asks again for the same reason, docs/lifecycle.md.)"""
    fut = client.call_async(req)
    ex.spin_until_future_complete(fut, timeout_sec=timeout_s)
    if fut.done():
        return fut.result()
    client.remove_pending_request(fut)
    return None


def call(ex, client, req, timeout_s=5.0, tries=4):
    """A query (get_state, get_available_transitions: asking again changes nothing), asked again
    if its answer is lost."""
    for _ in range(tries):
        r = call_once(ex, client, req, timeout_s)
        if r is not None:
            return r
    raise AssertionError(f"no answer from {client.srv_name} to {tries} requests of {timeout_s} s each")


def test_the_launcher_arms_every_managed_node_and_a_deactivated_valve_closes_while_the_run_goes_on(runs, monkeypatch):
    lease = DomainLease()
    domain = lease.domain_id
    lease.release()  # (the run takes this domain; the probe only joins it)
    for k, v in ros_environment(domain).items():
        monkeypatch.setenv(k, v)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    probe = rclpy.create_node("lifecycle_probe", context=ctx, start_parameter_services=False)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(probe)
    sets = ("duration_s=30", "summary.settle_after_s=10")
    try:
        p, bag = runs.start("line_tension_ideal_surge.yaml", *sets, extra=("--domain-id", str(domain)))
        get = probe.create_client(GetState, "/valve_front_1/get_state")
        change = probe.create_client(ChangeState, "/valve_front_1/change_state")
        avail = probe.create_client(GetAvailableTransitions, "/valve_front_1/get_available_transitions")
        wait_for(lambda: get.service_is_ready() and change.service_is_ready(), 120, "valve_front_1's lifecycle")
        wait_for(lambda: call(ex, get, GetState.Request()).current_state.label == "active", 120, "the valve armed")
        sim_ns = [0]  # (deactivated once the run has started: before it, a node not active holds up the start)
        probe.create_subscription(Clock, T.CLOCK.name, lambda m: sim_ns.__setitem__(0, stamp_ns(m.clock)), 10)

        def running() -> bool:
            ex.spin_once(timeout_sec=0.1)
            return sim_ns[0] >= 3_000_000_000

        wait_for(running, 120, "the run at 3 s of sim time")
        labels = {d.transition.label for d in call(ex, avail, GetAvailableTransitions.Request()).available_transitions}
        assert labels == {"deactivate", "shutdown"}
        req = ChangeState.Request()
        req.transition.label = "deactivate"
        t_before = sim_ns[0]  # (the probe's clock lags the plant's: the call comes after this step)
        r = call_once(ex, change, req)  # (not asked again: a transition is not a query)
        assert r.success if r is not None else call(ex, get, GetState.Request()).current_state.label == "inactive"
        t_end = time.monotonic() + 0.5  # (then the clock past the step the valve was at when it answered)
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        t_after = sim_ns[0]
        assert call(ex, get, GetState.Request()).current_state.label == "inactive"
        bad = ChangeState.Request()
        bad.transition.label = "deactivate"  # (not from inactive: refused, and nothing changes)
        r = call_once(ex, change, bad)
        assert r is None or not r.success  # (its answer lost: the state, asked next, says it stayed)
        assert call(ex, get, GetState.Request()).current_state.label == "inactive"
        out, err = p.communicate(timeout=600)
    finally:
        ex.shutdown(timeout_sec=1.0)
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert p.returncode == 0, err[-3000:]
    events: dict[str, list[str]] = {}
    states, sup = [], []
    for m in read_raw(bag):
        if m.topic == T.SUPERVISOR_STATUS.name:
            st = deserialize_message(m.data, message_type(m.type))
            sup.append((stamp_ns(st.header.stamp), st.status[0].message))
        if m.topic.endswith("/transition_event"):
            ev = deserialize_message(m.data, message_type(m.type))
            events.setdefault(m.topic.split("/")[1], []).append(ev.goal_state.label)
        elif m.topic == T.valve_state("front_1").name:
            states.append(deserialize_message(m.data, message_type(m.type)))
    # armed by the launcher before the start (recorded although published before it), each
    # transition through its transition state, as rcl publishes them
    arming = ["configuring", "inactive", "activating", "active"]
    for n in MANAGED:
        assert events.get(n, [])[:4] == arming, (n, events.get(n))
    assert events["valve_front_1"] == [*arming, "deactivating", "inactive"]
    assert "plant" not in events and "sensors" not in events  # (the simulator is not managed)
    # the valve followed its commands, then - from one step on, to the end - refused every one
    k = next(
        i for i, s in enumerate(states) if i > 0 and s.command == 0.0 and all(x.command == 0.0 for x in states[i:])
    )
    before, after = states[:k], states[k:]
    first = stamp_ns(after[0].header.stamp)
    dt_ns = stamp_ns(states[1].header.stamp) - stamp_ns(states[0].header.stamp)
    assert t_before <= first <= t_after + dt_ns, (t_before, first, t_after)  # (refused from its call on)
    assert any(abs(s.command) > 0.05 for s in before), "the valve never acted before its deactivation"
    assert len(after) > 20, f"deactivated at {stamp_ns(after[0].header.stamp) / 1e9:.2f} s: too late to judge"
    assert all(abs(b.opening) <= abs(a.opening) + 1e-12 for a, b in zip(after, after[1:], strict=False))
    assert abs(after[-1].opening) < 1e-3 and not any(s.fail_safe for s in after)  # closed, not a latched fault
    # the supervisor saw it (item 4: every node's lifecycle): degraded, naming the node, from the
    # deactivation on - not by the arming before the start - and never failed safe for it
    inactive = "node valve_front_1 not active (lifecycle;"
    assert not any(inactive in why for ns, why in sup if ns < t_before), "degraded by the arming"
    seen = [ns for ns, why in sup if inactive in why]
    assert seen and t_before <= seen[0] <= t_after + 2 * dt_ns and seen[-1] == sup[-1][0], (t_before, seen[:1])
    assert not any(why.startswith("fail_safe") for _, why in sup)
