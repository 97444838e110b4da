"""The topic contract: every topic of the graph - name, message type, QoS, who publishes it and who
subscribes - in one place. Nodes, launcher, recorder, summary, report and tests import the names
from here; no topic string is typed anywhere else.

A node *kind* is a node's name without its id (`valve` for valve_front_1, `clamp_valve` for
clamp_valve_pos). The recorder subscribes to every topic and is not listed; the plant subscribes to
every barrier answer (NodeSpec.answer in hmr.graph) besides what is listed here."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Every data topic: reliable, volatile, a deep queue (lockstep keeps at most a few steps in flight).
DATA_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    durability=DurabilityPolicy.VOLATILE,
)
# A subscription to a topic listed in the scenario's qos.best_effort_topics: best effort, so it
# matches a hardware driver's sensor-data writer (best effort, as rclpy's qos_profile_sensor_data)
# as well as the simulator's reliable one (DDS: a best-effort reader matches both kinds of writer).
BEST_EFFORT_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT,
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    durability=DurabilityPolicy.VOLATILE,
)
# Announcements that late joiners must still see.
LATCHED_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


class Topic(NamedTuple):
    """(name, type): unpacks as the pair the node specs carry."""

    name: str
    type: str  # "package/msg/Type"


@dataclass(frozen=True)
class Contract:
    topic: Topic
    publisher: tuple[str, ...]  # node kinds that may publish it (one per run)
    subscribers: tuple[str, ...]  # node kinds that subscribe (besides the recorder)
    latched: bool = False
    doc: str = ""

    @property
    def qos(self) -> QoSProfile:
        return LATCHED_QOS if self.latched else DATA_QOS


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock")
RELATIVE_MOTION = Topic("/sim/relative_motion", "nav_msgs/msg/Odometry")
PLANT_STATE = Topic("/sim/state", "hmr_msgs/msg/PlantState")
EXCITATION = Topic("/sim/excitation", "geometry_msgs/msg/WrenchStamped")
LINE_STATES = Topic("/sim/line_states", "hmr_msgs/msg/LineStateArray")
ACTUATOR_STATES = Topic("/sim/actuator_states", "hmr_msgs/msg/ActuatorStateArray")
DAMPER_STATES = Topic("/sim/damper_states", "hmr_msgs/msg/DamperStateArray")
MEAS_POSITION = Topic("/sensors/relative_position", "hmr_msgs/msg/PositionMeasurement")
MEAS_TENSIONS = Topic("/sensors/line_tensions", "hmr_msgs/msg/LineStateArray")
ESTIMATE = Topic("/estimator/relative_motion", "nav_msgs/msg/Odometry")
ESTIMATOR_STATE = Topic("/estimator/state", "hmr_msgs/msg/MotionEstimate")
SETPOINTS = Topic("/allocator/tension_setpoints", "hmr_msgs/msg/TensionSetpoints")
SUPERVISOR_STATUS = Topic("/supervisor/status", "diagnostic_msgs/msg/DiagnosticArray")
RECORDER_PROGRESS = Topic("/recorder/progress", "rosgraph_msgs/msg/Clock")
READY = Topic("/hmr/ready", "diagnostic_msgs/msg/DiagnosticStatus")
LOCKSTEP_PROGRESS = Topic("/hmr/lockstep/progress", "diagnostic_msgs/msg/DiagnosticStatus")
LOCKSTEP_FAULT = Topic("/hmr/lockstep/fault", "diagnostic_msgs/msg/DiagnosticStatus")
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")  # (the standard topic)
FAULT_MARKERS = Topic("/sim/faults", "diagnostic_msgs/msg/DiagnosticArray")

VALVE_COMMAND = "/actuators/{id}/valve_command"
VALVE_STATE = "/valves/{id}/state"
CLAMP_COMMAND = "/clamp_valves/{id}/command"


def valve_command(actuator_id: str) -> Topic:
    return Topic(VALVE_COMMAND.format(id=actuator_id), "hmr_msgs/msg/ValveCommand")


def valve_state(actuator_id: str) -> Topic:
    return Topic(VALVE_STATE.format(id=actuator_id), "hmr_msgs/msg/ValveState")


def transition_event(node: str) -> str:
    """A managed node's ~/transition_event (lifecycle_msgs/TransitionEvent, latched): relative, so it
    resolves in the graph's namespace as the node's own private name does."""
    return f"{node}/transition_event"


def clamp_command(side_id: str) -> Topic:
    return Topic(CLAMP_COMMAND.format(id=side_id), "hmr_msgs/msg/ClampCommand")


CONTRACT: tuple[Contract, ...] = (
    Contract(CLOCK, ("plant",), (), doc="sim time; one message = one lockstep step (for tools and the recorder)"),
    Contract(RELATIVE_MOTION, ("plant",), (), doc="ground truth: cargo relative to the HTV deck (for tools)"),
    Contract(
        PLANT_STATE,
        ("plant",),
        ("sensors", "clamp_valve", "tension_demand"),
        doc="the step's ground truth and tick, authenticated (what the control path takes)",
    ),
    Contract(EXCITATION, ("plant",), (), doc="external wave force"),
    Contract(LINE_STATES, ("plant",), ("sensors",), doc="every line's tension (standard lines, then actuators')"),
    Contract(
        ACTUATOR_STATES, ("plant",), ("supervisor",), doc="per actuator: tension, pressure, stroke, flow, power, energy"
    ),
    Contract(DAMPER_STATES, ("plant",), ("supervisor",), doc="clamping: per device pressures, stroke, force"),
    Contract(
        FAULT_MARKERS,
        ("plant",),
        (),
        doc="ground truth of the injected faults (a run with faults): each one's status, active or not, at the "
        "first step and at every step the active set changes",
    ),
    Contract(MEAS_POSITION, ("sensors",), ("estimator", "supervisor"), doc="noisy, decimated position samples"),
    Contract(MEAS_TENSIONS, ("sensors",), ("estimator", "actuator", "supervisor"), doc="load cells"),
    Contract(ESTIMATE, ("estimator",), (), doc="the Kalman estimate as Odometry"),
    Contract(ESTIMATOR_STATE, ("estimator",), ("allocator", "supervisor"), doc="state, covariance, NIS, wave force"),
    Contract(SETPOINTS, ("allocator", "tension_demand"), ("actuator",), doc="per actuator tension setpoint"),
    Contract(
        SUPERVISOR_STATUS,
        ("supervisor",),
        ("clamp_valve", "valve", "allocator"),
        doc="the system's supervisor (every system's): normal / degraded / fail-safe (latched), every step",
    ),
    Contract(RECORDER_PROGRESS, ("recorder",), ("plant",), doc="the recorder's barrier answer"),
    Contract(READY, ("*",), ("plant",), latched=True, doc="start gate: a node's endpoints all matched"),
    Contract(
        LOCKSTEP_PROGRESS,
        ("plant",),
        (),
        latched=True,
        doc="the stepper's started / running / done, step, sim time, real-time factor (the launcher reads it)",
    ),
    Contract(
        LOCKSTEP_FAULT,
        ("plant",),
        (),
        latched=True,
        doc="the stepper's faults (ERROR: the run stops; WARN: a fail-safe loss); the launcher reads it",
    ),
    Contract(
        DIAGNOSTICS,
        ("supervisor", "*"),  # (its node spec's: the supervisor; in real time every node's, by the launcher)
        ("supervisor",),  # (real time: the clock owner's per-node latency, its deadline monitor)
        doc="the supervisor's state (lockstep: on a change and once a sim second); real time: each node's "
        "deadline statistics too, and the clock owner's per-node latency (hmr_runtime.timing)",
    ),
    Contract(
        Topic(VALVE_COMMAND, "hmr_msgs/msg/ValveCommand"), ("actuator",), ("valve",), doc="signed opening command"
    ),
    Contract(
        Topic(VALVE_STATE, "hmr_msgs/msg/ValveState"),
        ("valve",),
        ("plant", "supervisor"),
        doc="the valve's actual opening",
    ),
    Contract(
        Topic(CLAMP_COMMAND, "hmr_msgs/msg/ClampCommand"),
        ("clamp_valve",),
        ("plant",),
        doc="control-valve diameter per side",
    ),
)


def contract_for(name: str) -> Contract:
    """The contract entry of a concrete topic name (per-id topics match their pattern)."""
    for c in CONTRACT:
        pattern = c.topic.name
        if name == pattern:
            return c
        if "{id}" in pattern:
            head, tail = pattern.split("{id}")
            if name.startswith(head) and name.endswith(tail) and "/" not in name[len(head) : len(name) - len(tail)]:
                return c
    raise KeyError(f"topic {name!r} is not in the contract (hmr_runtime.topics)")


def in_namespace(name: str) -> str:
    """The name a node gives rclpy for a contract topic: its relative form (/sim/state -> sim/state).

    The contract and the bags keep the absolute names; a node in the root namespace resolves the
    relative form to the same topic, and one started with `-r __ns:=/rig1` to /rig1/sim/state - so
    a namespace moves the whole graph, /clock and /diagnostics with it (two rigs on one domain never
    see each other's steps). A private (~/) or already relative name is left as it is."""
    return name[1:] if name.startswith("/") else name


def graph_name(fq_name: str, namespace: str) -> str | None:
    """A discovered (fully qualified) topic's name in the graph of `namespace`: /rig1/sim/state ->
    /sim/state in /rig1; None for a topic outside it (another rig's). In the root namespace every
    topic is the graph's (as `ros2 bag record -a` would take it)."""
    if namespace == "/":
        return fq_name
    return fq_name[len(namespace) :] if fq_name.startswith(namespace + "/") else None


def check_namespace(ns: str) -> str:
    """A graph's namespace as given (--namespace): absolute, ROS name rules (rclpy's check); the
    error names the input."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    try:
        validate_namespace(ns)
    except InvalidNamespaceException as e:
        raise ValueError(f"namespace {ns!r} is not a ROS namespace: {str(e).splitlines()[0].rstrip(':')}") from None
    return ns


# The node kinds a hardware driver stands where at a rig (HIL): the sensors (position, load cells)
# and the valve drivers (their valves' states; a clamp valve driver's command to its valve). The
# topics they publish are the HIL boundary: in real time read best effort by default (qos.best_effort_topics).
HIL_DRIVER_KINDS = ("sensors", "valve", "clamp_valve")


def kind_of(node_name: str) -> str:
    """valve_front_1 -> valve, clamp_valve_pos -> clamp_valve, plant -> plant."""
    for kind in ("clamp_valve", "actuator", "valve"):
        if node_name.startswith(kind + "_"):
            return kind
    return node_name
