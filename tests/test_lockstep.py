"""The lockstep stepper (hmr_runtime.lockstep) without DDS: its owner and its barrier nodes on fake
I/O (tests/fakeio.py), the executor a stand-in that routes what was published. The start gate, one
step per answer round, a node that does not answer named with its topic, a lost fail-safe node
dropped from the barrier with the owner's fail-safe applied, and the reports on their topics."""

from diagnostic_msgs.msg import DiagnosticStatus
from fakeio import fake_ros
from rosgraph_msgs.msg import Clock

from hmr_runtime import topics as T
from hmr_runtime.lockstep import FAULT, Answer, Lockstep, values
from hmr_runtime.node import GraphNode, peer_params, stamp_ns, to_stamp


class RoutingExecutor:
    """Stand-in for the node loop: each spin delivers what was published (no waiting)."""

    def __init__(self, io, on_spin=None) -> None:
        self.io, self.on_spin, self.spins = io, on_spin, 0

    def add_node(self, node) -> None:
        pass

    def spin_once(self, timeout_sec=None) -> None:
        self.spins += 1
        if self.on_spin is not None:
            self.on_spin(self.spins)
        self.io.route()


class Owner(GraphNode):
    """A clock owner publishing /clock only."""

    def __init__(self) -> None:
        super().__init__("owner", {})
        self.publisher(T.CLOCK.name, Clock)


class Echo(GraphNode):
    """Answers each /clock on its own topic with the same stamp (unless muted)."""

    def __init__(self) -> None:
        super().__init__("echo", {"answer_topic": str})
        self.muted = False
        self.publisher(self.p["answer_topic"], Clock)
        self.subscription(T.CLOCK.name, Clock, self.on_clock)

    def on_clock(self, msg: Clock) -> None:
        if not self.muted:
            self.publish(self.p["answer_topic"], Clock(clock=msg.clock))


def setup(io, n_echo=2, fail_safe=(False, False), **kw):
    owner = io.make(Owner, peer_params({T.CLOCK.name: 0}))
    echoes = [io.make(Echo, {**peer_params({T.CLOCK.name: 0}), "answer_topic": f"/echo{i}"}) for i in range(n_echo)]
    barrier = [Answer(f"echo{i}", f"/echo{i}", T.CLOCK.type, fail_safe[i]) for i in range(n_echo)]
    ex = RoutingExecutor(io, kw.pop("on_spin", None))
    st = Lockstep(owner, barrier, ["echo0", "echo1"][:n_echo], executor=ex, **kw)
    return owner, echoes, st


def ready(io, owner, names):
    owner.ready = True
    for n in names:
        io.deliver(T.READY.name, DiagnosticStatus(name=n))


def reports(io, topic):
    return io.sent.get(topic, [])


def test_a_run_steps_once_per_answer_round_and_reports_started_and_done():
    with fake_ros() as io:
        owner, _, st = setup(io, step_timeout_s=5.0, startup_timeout_s=5.0, dt_s=0.1)
        ready(io, owner, ["echo0", "echo1"])
        advanced = []

        def advance(k, t_ns):
            assert all(st.answers[a.topic] == t_ns for a in st.barrier)  # every answer of step k is in
            advanced.append(k)

        code = st.run(5, False, lambda t: owner.publish(T.CLOCK.name, Clock(clock=to_stamp(t))), advance)
        assert code == 0 and advanced == [0, 1, 2, 3, 4]
        assert [stamp_ns(m.clock) for m in io.sent["/echo0"]] == [k * 100_000_000 for k in range(6)]
        prog = reports(io, T.LOCKSTEP_PROGRESS.name)
        assert prog[0].message == "started" and prog[-1].message == "done"
        assert values(prog[-1])["step"] == "5" and values(prog[-1])["of"] == "5"
        assert not reports(io, T.LOCKSTEP_FAULT.name)


def test_the_start_gate_waits_for_every_ready_and_names_who_is_missing():
    with fake_ros() as io:
        owner, _, st = setup(io, step_timeout_s=5.0, startup_timeout_s=0.0, dt_s=0.1)
        ready(io, owner, ["echo0"])
        assert st.wait_ready() == FAULT
        (f,) = reports(io, T.LOCKSTEP_FAULT.name)
        assert f.level == DiagnosticStatus.ERROR and f.name == "echo1" and "no ready from echo1" in f.message
        assert values(f)["waiting_for"] == "echo1"  # (the launcher asks these for their stacks)


def test_a_ready_that_arrives_in_the_last_spin_before_the_timeout_is_no_fault():
    with fake_ros() as io:
        owner, _, st = setup(
            io, step_timeout_s=5.0, startup_timeout_s=0.0, dt_s=0.1, on_spin=lambda k: ready(io, owner, ["echo1"])
        )
        ready(io, owner, ["echo0"])
        assert st.wait_ready() is None and st.executor.spins == 1
        assert not reports(io, T.LOCKSTEP_FAULT.name)


def test_a_node_that_does_not_answer_is_named_with_its_topic_and_the_step():
    with fake_ros() as io:
        owner, echoes, st = setup(io, step_timeout_s=0.0, startup_timeout_s=5.0, dt_s=0.1)
        ready(io, owner, ["echo0", "echo1"])
        echoes[1].muted = True
        owner.publish(T.CLOCK.name, Clock(clock=to_stamp(0)))
        assert st.wait_step(0, 0) == FAULT
        (f,) = reports(io, T.LOCKSTEP_FAULT.name)
        v = values(f)
        assert f.name == "echo1" and v["topic"] == "/echo1" and v["step"] == "0" and v["waiting_for"] == "echo1"


def test_a_lost_fail_safe_node_leaves_the_barrier_and_the_owner_applies_its_fail_safe():
    with fake_ros() as io:
        owner, echoes, st = setup(io, fail_safe=(False, True), step_timeout_s=5.0, startup_timeout_s=5.0, dt_s=0.1)
        lost = []
        st.on_lost = lambda a: lost.append(a) or "its valve is closed"
        ready(io, owner, ["echo0", "echo1"])
        echoes[1].muted = True
        io.peers["/echo1"] = 0  # its publisher is gone
        owner.publish(T.CLOCK.name, Clock(clock=to_stamp(0)))
        assert st.wait_step(0, 0) is None
        assert [a.node for a in lost] == ["echo1"] and [a.node for a in st.barrier] == ["echo0"]
        (w,) = reports(io, T.LOCKSTEP_FAULT.name)
        assert w.level == DiagnosticStatus.WARN and w.name == "echo1" and "its valve is closed" in w.message


def test_in_real_time_a_lost_fail_safe_node_is_dropped_too():
    with fake_ros() as io:
        owner, echoes, st = setup(io, fail_safe=(True, False), step_timeout_s=5.0, startup_timeout_s=5.0, dt_s=0.001)
        lost = []
        st.on_lost = lambda a: lost.append(a.node) or "its valve is closed"

        def advance(k, t_ns):
            if k == 1:  # its publisher leaves the graph during step 1
                io.peers["/echo0"] = 0

        ready(io, owner, ["echo0", "echo1"])
        code = st.run(4, True, lambda t: owner.publish(T.CLOCK.name, Clock(clock=to_stamp(t))), advance)
        assert code == 0 and lost == ["echo0"] and [a.node for a in st.barrier] == ["echo1"]


def test_a_lost_node_without_a_fail_safe_is_a_fault_not_a_loss():
    with fake_ros() as io:
        owner, echoes, st = setup(io, step_timeout_s=0.0, startup_timeout_s=5.0, dt_s=0.1)
        ready(io, owner, ["echo0", "echo1"])
        echoes[0].muted = True
        io.peers["/echo0"] = 0
        owner.publish(T.CLOCK.name, Clock(clock=to_stamp(0)))
        assert st.wait_step(0, 0) == FAULT and [a.node for a in st.barrier] == ["echo0", "echo1"]


def test_an_owner_fault_while_advancing_stops_the_run_named():
    with fake_ros() as io:
        owner, _, st = setup(io, step_timeout_s=5.0, startup_timeout_s=5.0, dt_s=0.1)
        ready(io, owner, ["echo0", "echo1"])
        code = st.run(
            5,
            False,
            lambda t: owner.publish(T.CLOCK.name, Clock(clock=to_stamp(t))),
            lambda k, t: "plant state not finite at step 2" if k == 2 else None,
        )
        assert code == FAULT
        (f,) = reports(io, T.LOCKSTEP_FAULT.name)
        assert f.name == "owner" and values(f)["step"] == "2" and "not finite" in f.message
