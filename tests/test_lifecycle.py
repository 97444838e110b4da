"""Managed nodes (issue 11 item 2; hmr_runtime.lifecycle) without DDS: the state machine as ROS 2's,
and each commanding node refusing commands until active - its safe output instead (a valve driven
closed, a zero valve command, the pretension, a closed clamp valve), again once deactivated, and
back to its commands once active again. Over DDS (the launcher arming, `ros2 lifecycle`'s
services, a valve deactivated mid-run): tests/dds/test_lifecycle_graph.py."""

from __future__ import annotations

import pytest
from conftest import SCENARIOS
from fakeio import fake_ros
from hmr_msgs.msg import LineState, LineStateArray, MotionEstimate, PlantState, TensionSetpoints, ValveCommand

from hmr import launcher, scenario
from hmr_runtime import lifecycle as L
from hmr_runtime import topics as T
from hmr_runtime.memory import node_class
from hmr_runtime.node import peer_params, stamp_ns, to_stamp

DT_NS = 50_000_000


def test_the_state_machine_takes_the_ros_transitions_and_refuses_the_rest_naming_the_state():
    lc = L.Lifecycle()
    assert lc.state == L.UNCONFIGURED and not lc.active
    ok, why = lc.trigger(L.ACTIVATE)
    assert not ok and "'unconfigured'" in why and lc.state == L.UNCONFIGURED
    assert lc.trigger(0, "configure") == (True, "") and lc.state == L.INACTIVE  # (by label, id 0, as rcl takes it)
    assert lc.trigger(L.ACTIVATE) == (True, "") and lc.active
    assert sorted(lc.available()) == [L.DEACTIVATE, L.ACTIVE_SHUTDOWN]
    assert lc.trigger(0, "deactivate")[0] and lc.state == L.INACTIVE
    assert lc.trigger(0, "cleanup")[0] and lc.state == L.UNCONFIGURED
    assert lc.trigger(0, "shutdown")[0] and lc.state == L.FINALIZED and lc.available() == []
    assert not lc.trigger(0, "configure")[0]
    requested = [h[1] for h in lc.history if h[0] in L.TRANSITIONS]
    assert requested == ["configure", "activate", "deactivate", "cleanup", "shutdown"]
    # each through its transition state, left by transition_success, as rcl_lifecycle's default
    # state machine (the states each one passes, and the ids lifecycle_msgs/Transition gives them)
    passed = [L.STATE_LABELS[h[3]] for h in lc.history]
    assert passed == ["configuring", "inactive", "activating", "active", "deactivating", "inactive",
                      "cleaningup", "unconfigured", "shuttingdown", "finalized"]  # fmt: skip
    from lifecycle_msgs.msg import State, Transition

    assert [h[0] for h in lc.history] == [
        Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ON_CONFIGURE_SUCCESS,
        Transition.TRANSITION_ACTIVATE, Transition.TRANSITION_ON_ACTIVATE_SUCCESS,
        Transition.TRANSITION_DEACTIVATE, Transition.TRANSITION_ON_DEACTIVATE_SUCCESS,
        Transition.TRANSITION_CLEANUP, Transition.TRANSITION_ON_CLEANUP_SUCCESS,
        Transition.TRANSITION_UNCONFIGURED_SHUTDOWN, Transition.TRANSITION_ON_SHUTDOWN_SUCCESS,
    ]  # fmt: skip
    assert {h[1] for h in lc.history if h[0] not in L.TRANSITIONS} == {"transition_success"}
    assert (
        L.ACTIVATING == State.TRANSITION_STATE_ACTIVATING
        and L.ERRORPROCESSING == State.TRANSITION_STATE_ERRORPROCESSING
    )
    assert len(L.GRAPH) == 25  # (rcl's: 7 requested, 18 leaving the six transition states)
    assert not L.Lifecycle().trigger(0, "no_such")[0]
    lc = L.Lifecycle()
    assert lc.trigger(L.ACTIVATE, "configure")[0] and lc.state == L.INACTIVE  # (the label wins, as in rclcpp)


def test_a_node_s_refusal_goes_back_and_its_error_through_errorprocessing_to_unconfigured():
    """As rcl: a node's FAILURE leaves the transition state back to where it came from
    (transition_failure); an exception (ERROR) to errorprocessing, then unconfigured; a transition
    not available from the state changes nothing."""
    lc = L.Lifecycle(hook=lambda label, a, b: "no calibration" if label == "activate" else None)
    assert lc.trigger(L.CONFIGURE)[0]
    ok, why = lc.trigger(L.ACTIVATE)
    assert not ok and "no calibration" in why and lc.state == L.INACTIVE
    assert lc.history[-2:] == [
        (L.ACTIVATE, "activate", L.INACTIVE, L.ACTIVATING),
        (31, "transition_failure", L.ACTIVATING, L.INACTIVE),
    ]

    def boom(label, a, b):
        if label == "activate":
            raise RuntimeError("driver not found")

    lc = L.Lifecycle(hook=boom)
    assert lc.trigger(L.CONFIGURE)[0]
    ok, why = lc.trigger(L.ACTIVATE)
    assert not ok and "driver not found" in why and "errorprocessing -> unconfigured" in why
    assert [L.STATE_LABELS[h[3]] for h in lc.history[2:]] == ["activating", "errorprocessing", "unconfigured"]
    assert [h[1] for h in lc.history[2:]] == ["activate", "transition_error", "transition_success"]
    n = len(lc.history)
    assert not lc.trigger(L.DEACTIVATE)[0] and len(lc.history) == n and lc.state == L.UNCONFIGURED


def spec_of(name, node):
    sc = scenario.load(SCENARIOS / name)
    specs, _ = launcher.graph_with_recorder(sc, __import__("pathlib").Path("bag"))
    return next(s for s in specs if s.name == node)


def make(io, name, node, arm, **params):
    s = spec_of(name, node)
    return io.make(node_class(s.module), {**s.params, **params, **peer_params({T.CLOCK.name: 0})}, name=node, arm=arm)


def command(k, x):
    m = ValveCommand(valve_id="front_1", command=x)
    m.header.stamp = to_stamp(k * DT_NS)
    return m


def test_a_valve_refuses_commands_until_active_and_closes_again_when_deactivated():
    with fake_ros() as io:
        v = make(io, "line_tension_ideal_surge.yaml", "valve_front_1", False, supervised=False, mode="lockstep")
        topic = T.valve_state("front_1").name
        assert v.lifecycle.label == "unconfigured" and not v.active
        io.fire_timers()
        assert not v.ready  # (its endpoints need no peers here: not ready because not active)
        io.deliver(T.valve_command("front_1").name, command(0, 0.8))
        (s,) = io.sent[topic]
        assert s.command == 0.0 and s.opening == 0.0 and not s.fail_safe  # refused: closed, not a latched fault
        assert v.change_lifecycle(0, "configure")[0] and not v.active
        assert v.change_lifecycle(0, "activate")[0] and v.active
        io.fire_timers()
        assert v.ready
        for k in range(1, 21):
            io.deliver(T.valve_command("front_1").name, command(k, 0.8))
        opened = io.sent[topic][-1]
        assert opened.command == 0.8 and opened.opening > 0.5
        assert v.change_lifecycle(0, "deactivate")[0]
        for k in range(21, 61):
            io.deliver(T.valve_command("front_1").name, command(k, 0.8))
        after = io.sent[topic][21:]
        assert all(m.command == 0.0 for m in after)  # every step refused, not only on average
        assert all(b.opening <= a.opening for a, b in zip(after, after[1:], strict=False))  # driven closed, no kick
        assert abs(after[-1].opening) < 0.01 and not any(m.fail_safe for m in after)
        assert v.change_lifecycle(0, "activate")[0]
        io.deliver(T.valve_command("front_1").name, command(61, 0.8))
        assert io.sent[topic][-1].command == 0.8  # active again: its commands again


def test_an_actuator_controller_commands_its_valve_closed_until_active():
    with fake_ros() as io:
        a = make(io, "line_tension_ideal_surge.yaml", "actuator_front_1", False)
        sp = TensionSetpoints(actuator_ids=["front_1"], tension_n=[1.5e6])
        meas = LineStateArray(lines=[LineState(name="front_1", tension_n=1.0e6)])
        out = T.valve_command("front_1").name
        for k in range(3):
            sp.header.stamp = meas.header.stamp = to_stamp(k * DT_NS)
            if k == 2:
                assert a.change_lifecycle(0, "configure")[0] and a.change_lifecycle(0, "activate")[0]
            io.deliver(T.SETPOINTS.name, sp)
            io.deliver(T.MEAS_TENSIONS.name, meas)
        cmds = [m.command for m in io.sent[out]]
        assert cmds[:2] == [0.0, 0.0] and cmds[2] != 0.0  # (0.5 MN short of its setpoint: it opens)


def test_an_allocator_holds_the_pretension_until_active():
    with fake_ros() as io:
        al = make(io, "line_tension_ideal_surge.yaml", "allocator", False, supervised=False)
        est = MotionEstimate(position_m=0.1, velocity_m_s=0.05)
        for k in range(3):
            est.header.stamp = to_stamp(k * DT_NS)
            if k == 2:
                assert al.change_lifecycle(0, "configure")[0] and al.change_lifecycle(0, "activate")[0]
            io.deliver(T.ESTIMATOR_STATE.name, est)
        sent = io.sent[T.SETPOINTS.name]
        pre = [float(t) for t in al.allocator.pretension().tensions_n]
        assert [list(m.tension_n) for m in sent[:2]] == [pre, pre]
        assert list(sent[2].tension_n) != pre and sent[2].force_demand_n != 0.0


def test_a_clamp_valve_is_closed_until_active_without_latching_a_fault():
    with fake_ros() as io:
        cv = make(io, "clamping_base_5.yaml", "clamp_valve_pos", False)
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

        out = T.clamp_command("pos").name
        for k in range(2):
            st = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.OK, name="s", message="ok")])
            st.header.stamp = to_stamp(k * DT_NS)
            tick = PlantState()
            tick.header.stamp = to_stamp(k * DT_NS)
            if k == 1:
                assert cv.change_lifecycle(0, "configure")[0] and cv.change_lifecycle(0, "activate")[0]
            io.deliver(T.SUPERVISOR_STATUS.name, st)
            io.deliver(T.PLANT_STATE.name, tick)
        a, b = io.sent[out]
        assert stamp_ns(a.header.stamp) == 0 and a.control_valve_diameter_m == 0.0 and not a.fail_safe
        assert b.control_valve_diameter_m > 0.0 and not cv.core.fail_safe


@pytest.mark.parametrize(
    "name",
    ["line_tension_ideal_surge.yaml", "clamping_base_5.yaml", "closed_loop_beyond_lee_hydraulic.yaml"],
)
def test_every_control_and_driver_node_is_managed_and_the_simulator_is_not(name):
    sc = scenario.load(SCENARIOS / name)
    specs, _ = launcher.graph_with_recorder(sc, __import__("pathlib").Path("bag"))
    with fake_ros() as io:
        managed = {}
        for s in specs:
            if s.name == "recorder":
                continue
            n = io.make(node_class(s.module), {**s.params, **peer_params({T.CLOCK.name: 0})}, name=s.name, arm=False)
            managed[s.name] = n.lifecycle is not None
    sim = {"plant", "sensors"}
    assert {n for n, m in managed.items() if not m} == sim & set(managed)


class FakeFuture:
    def __init__(self):
        self.result_ = None
        self.is_done = False

    def done(self):
        return self.is_done

    def result(self):
        return self.result_


class FakeService:
    """A stand-in for one managed node's lifecycle services as the launcher's clients see them: a
    real Lifecycle behind them; `lose` drops the next n replies (as Fast DDS does when a service's
    reply writer has not matched the client yet) although the request took effect."""

    def __init__(self, lc, lose=0, refuse=()):
        self.lc, self.lose, self.refuse = lc, lose, set(refuse)

    def client(self, kind):
        svc = self

        class Client:
            def service_is_ready(self):
                return True

            def remove_pending_request(self, fut):
                pass

            def call_async(self, req):
                from lifecycle_msgs.msg import State
                from lifecycle_msgs.srv import ChangeState, GetState

                f = FakeFuture()
                if kind == "change":
                    label = req.transition.label
                    ok = label not in svc.refuse and svc.lc.trigger(0, label)[0]
                    f.result_ = ChangeState.Response(success=ok)
                else:
                    f.result_ = GetState.Response(current_state=State(id=svc.lc.state, label=svc.lc.label))
                if svc.lose:
                    svc.lose -= 1  # (never answered)
                else:
                    f.is_done = True
                return f

        return Client()


def armer_for(services, monkeypatch):
    from hmr import monitor

    clock = [0.0]
    monkeypatch.setattr(monitor.time, "monotonic", lambda: clock[0])
    a = monitor.Armer.__new__(monitor.Armer)
    from lifecycle_msgs.srv import ChangeState, GetState

    a._change_req, a._get_req = ChangeState.Request, GetState.Request
    a.change = {n: s.client("change") for n, s in services.items()}
    a.get = {n: s.client("get") for n, s in services.items()}
    a.state = {n: "unconfigured" for n in services}
    a.pending, a.refused, a.armed, a.retries = {}, {}, [], 0
    return a, clock


def test_the_launcher_arms_through_lost_replies_and_names_a_real_refusal(monkeypatch):
    from hmr import monitor

    ok, lossy = L.Lifecycle(), L.Lifecycle()
    a, clock = armer_for({"v1": FakeService(ok), "v2": FakeService(lossy, lose=1)}, monkeypatch)
    for _ in range(5):
        assert a.poll() is None
    assert ok.active and a.armed == ["v1"] and lossy.state == L.INACTIVE  # (configured; its reply lost)
    clock[0] += monitor.ARM_RETRY_S + 0.1  # no answer: ask its state, go on from there
    for _ in range(5):
        assert a.poll() is None
    assert lossy.active and sorted(a.armed) == ["v1", "v2"] and a.retries == 1
    bad = L.Lifecycle()
    a, clock = armer_for({"v3": FakeService(bad, refuse={"activate"})}, monkeypatch)
    out = [a.poll() for _ in range(6)]
    why = next(w for w in out if w)
    assert "v3 refused the lifecycle transition 'activate'" in why and "its state now 'inactive'" in why
    # an error in the node's part (an exception): errorprocessing, then unconfigured - named, not
    # configured and activated again forever

    def boom(label, a, b):
        if label == "activate":
            raise RuntimeError("no valve on the bus")

    a, clock = armer_for({"v4": FakeService(L.Lifecycle(hook=boom))}, monkeypatch)
    out = [a.poll() for _ in range(8)]
    why = next(w for w in out if w)
    assert "v4 refused the lifecycle transition 'activate'" in why and "its state now 'unconfigured'" in why
