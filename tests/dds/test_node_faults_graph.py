"""The catalogue's node faults (issue 11 item 5; hmr_runtime.node_faults) through the DDS graph -
a process to kill or hang: the line tension supervisor killed (SIGKILL) at 15 s - the valves trip
within two control periods, every valve then closed and holding, the allocator at the pretension,
the run complete; the allocator hung at 15 s is named by the stepper with its topic and step
within the lockstep timeout, the run stopped there, and the bag holds everything published up to
it; in real time the same hang is late within three steps and silent within half a second and two
steps, and every valve closes and holds. (The in-process catalogue: tests/test_fault_catalogue.py.)"""

from __future__ import annotations

import pytest
from conftest import REPO

from hmr import faultcat, scenario

pytestmark = pytest.mark.dds
CATALOGUE = REPO / "ros_ws" / "scenarios" / "faults"


def test_a_killed_supervisor_is_seen_at_its_missing_step_and_every_valve_closes_and_holds():
    path = CATALOGUE / "node_crash.yaml"
    dt = scenario.load(path).dt_s
    o = faultcat.run_case(path)
    assert o.complete and not o.stopped, o  # (a designed fail-safe: the run goes on without it)
    # killed before its status of 15 s: the valves and the allocator, joined with the status of the
    # step before, react on the next step - or on this one, if their own watch of the lost process
    # fires before their input of 15 s comes (a wall-clock race: a local run had a valve trip at
    # 15.00 s) - within two control periods (the bound): the step from which every valve
    # reports its fail-safe and the setpoints are the pretension, measured on their own outputs
    assert o.fail_safe_s is not None and 0.0 <= o.fail_safe_s <= 2 * dt + 1e-9, o
    assert o.first_sign_s is not None and 0.0 <= o.first_sign_s <= o.fail_safe_s, o
    assert "supervisor lost" in o.fail_safe_reason and o.valves_closed and o.pretension_held, o
    assert o.recording_dropped == {}, o  # (the recording check: nothing published is missing)


def test_a_hung_allocator_is_named_with_its_topic_and_step_and_the_bag_is_complete_to_there():
    path = CATALOGUE / "node_hang.yaml"
    o = faultcat.run_case(path)
    assert not o.complete and o.stopped_at_s == 0.0, o  # (it takes nothing from the step of t_s on)
    assert "node allocator stopped answering" in o.stopped and "step 300 (t = 15.000 s)" in o.stopped, o
    assert o.recording_dropped == {}, o  # (the recording check: nothing published is missing)


def test_a_hung_allocator_in_real_time_is_silent_within_half_a_second_and_every_valve_closes_and_holds():
    """The same hang in real time (the plant steps on the wall clock, as at a rig: nothing waits for
    the hung node). The clock owner counts every node's answers against the steps that came due
    (hmr_runtime.timing) and says a node's worsening at the step it happens: the allocator owes
    step 300 from its publication; it is late when that step is due (a step on, said at the next
    step's deadline) and silent when owed for silent_after_s; each said on /diagnostics at once and
    judged by the supervisor at its next step. Then every valve closed and holding to the end (the
    allocator itself publishes nothing more) - by the supervisor's fail-safe or by each valve's own
    watchdog on its commands gone stale (valves.stale_timeout_s, also 0.5 s), whichever comes
    first: what this test pins is the supervisor's detection - the run complete, the bag complete; the
    deadlines the hang made the run miss are said (exit 4, "real time not held")."""
    from hmr_runtime.timing import ChainTiming

    path = CATALOGUE / "node_hang.yaml"
    sc = scenario.load(path, ["mode=realtime", "duration_s=20"])
    dt, silent_s = sc.dt_s, ChainTiming(sc.dt_s, {}, set()).silent_after_s
    o = faultcat.run_case(path, ["mode=realtime", "duration_s=20"], graph=True)
    assert o.complete and not o.stopped and o.recording_complete and o.recording_dropped == {}, o
    assert o.deadlines.startswith("real time not held"), o
    # first sign: late - due a step after its publication (the owner's own step time after it),
    # said at the next step's deadline, judged at the supervisor's next step: at most three steps
    assert o.first_sign_s is not None and dt <= o.first_sign_s <= 3 * dt + 1e-9, o
    assert "node allocator" in o.first_sign or "nodes allocator" in o.first_sign, o
    # fail-safe: silent - said at the first step's deadline after silent_after_s, judged at the
    # supervisor's next step
    assert o.fail_safe_s is not None and silent_s <= o.fail_safe_s <= silent_s + 2 * dt + 1e-9, o
    assert "allocator" in o.fail_safe_reason.split(" silent")[0] and "silent" in o.fail_safe_reason, o
    assert o.valves_closed and not o.setpoints_to_end and not o.pretension_held, o
    assert "no setpoint after its node_hang" in faultcat.table([o]), faultcat.table([o])


@pytest.mark.parametrize("kind", ["message_loss", "message_delay", "topic_blackout"])
def test_a_topic_fault_through_the_graph_is_the_in_process_run_bit_for_bit(kind):
    """A link fault (hmr_runtime.link_faults) is applied by each subscriber, from seeded draws: each
    catalogue topic fault through the DDS graph (shortened to 17 s) gives the in-process run's
    valve states, setpoints and supervisor statuses exactly - its fail-safe included (the step its
    first message older than two control periods is judged) - and the recording is complete."""
    from hmr import inprocess
    from hmr_runtime import topics as T

    sc = scenario.load(CATALOGUE / f"{kind}.yaml", ["duration_s=17"])
    graph, code, stopped, dropped, complete = faultcat._through_graph(sc)
    assert code == 0 and stopped == "" and dropped == {} and complete, (stopped, dropped, complete)
    here = inprocess.run_graph(sc)

    def content(m):  # (the graph's hmr_msgs are signed, the in-process run's not: all but the signature)
        if hasattr(m, "auth"):
            m.auth = type(m.auth)()
        return str(m)

    for topic in (T.SUPERVISOR_STATUS.name, T.valve_state("front_1").name, T.SETPOINTS.name):
        assert [content(m) for m in graph[topic]] == [content(m) for m in here[topic]], topic
    topic = sc["faults"][0]["topic"]
    assert any(m.status[0].message.startswith(f"fail_safe: input {topic} age") for m in graph[
        T.SUPERVISOR_STATUS.name])  # fmt: skip


IN_PROCESS = sorted(p for p in CATALOGUE.glob("*.yaml") if not p.stem.startswith("node_"))


@pytest.mark.slow  # (the whole catalogue through the graph, ~5 min: make test-all, or `hmr faults --graph`)
@pytest.mark.parametrize("path", IN_PROCESS, ids=[p.stem for p in IN_PROCESS])
def test_every_catalogue_fault_through_the_graph_is_its_in_process_run_and_its_bag_is_complete_to_the_end(path):
    """Item 5's "the bag complete to the end", for every kind the in-process catalogue asserts
    (tests/test_fault_catalogue.py): through the DDS graph, recorded and read back from its bag,
    the supervisor's first sign and fail-safe (time and reason), the reaction and the run's end are
    the in-process run's, and every message published is in the bag."""
    here, there = faultcat.run_case(path), faultcat.run_case(path, graph=True)
    assert there.recording_complete and there.recording_dropped == {} and not there.stopped, there
    for f in ("first_sign_s", "first_sign", "fail_safe_s", "fail_safe_reason", "valves_closed", "pretension_held",
              "complete"):  # fmt: skip
        assert getattr(there, f) == getattr(here, f), (f, getattr(there, f), getattr(here, f))
