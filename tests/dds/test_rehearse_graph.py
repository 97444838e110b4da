"""`hmr rehearse` through the graph: a changed controller checked against a recorded run, in
lockstep and in real time. (Every system's unchanged stack rehearsed bit for bit: test_graph.py,
the digest test.)"""

from __future__ import annotations

import json

import pytest
from conftest import Runs
from rclpy.serialization import deserialize_message

from hmr.recorder.bag import read_raw
from hmr.rehearse import DIVERGED
from hmr_runtime import topics as T
from hmr_runtime.node import message_type, stamp_ns

pytestmark = pytest.mark.dds
SHORT = ("duration_s=6", "summary.settle_after_s=3", "excitation.ramp_s=2")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One recorded run of Lee's loop with the idealised actuators (6 s), shared by the tests here."""
    runs = Runs(tmp_path_factory.mktemp("rehearse"))
    try:
        rc, out, err, bag = runs.run("line_tension_ideal_surge.yaml", *SHORT, name="recorded")
        assert rc == 0, err
        yield runs, bag
    finally:
        runs.cleanup()


def value_at(bag, topic, t_s, field):
    """The field of topic's message stamped t_s, read from the bag independently of the comparison."""
    for m in read_raw(bag, {topic}):
        msg = deserialize_message(m.data, message_type(m.type))
        if stamp_ns(msg.header.stamp) == round(t_s * 1e9):
            return getattr(msg, field)
    raise AssertionError(f"no {topic} at {t_s} s in {bag}")


def test_a_changed_gain_diverges_first_in_the_allocator_and_is_named_with_both_values(recorded):
    runs, bag = recorded
    rc, out, err, new, s = runs.rehearse(bag, "controller.kp_kn_m=2500", name="kp")
    assert rc == DIVERGED, out + err
    assert "DIFFER" in out and "the outputs differ" in err
    assert s["exit"]["code"] == DIVERGED and s["exact"]  # (summary.json says what the process exits with)
    c = s["outputs"]
    f = c["first_divergence"]
    assert f["topic"] == T.SETPOINTS.name and f["field"] == "force_demand_n"
    assert f["recorded"] == value_at(bag, T.SETPOINTS.name, f["t_s"], "force_demand_n")
    assert f["new"] == value_at(new, T.SETPOINTS.name, f["t_s"], "force_demand_n")
    # upstream of the change nothing moved; downstream every actuator's commands did
    for t in (T.ESTIMATE.name, T.ESTIMATOR_STATE.name):
        assert c["topics"][t]["differing"] == 0 and c["topics"][t]["compared"] == c["topics"][t]["recorded"], t
    for a in ("front_1", "front_2", "aft_1", "aft_2"):
        assert c["topics"][T.valve_command(a).name]["differing"] > 0, a
    assert s["fed"]["identical"]  # and the replay itself fed what was recorded
    rows = {(r["topic"], r["field"]) for r in c["differences"]}
    assert (T.SETPOINTS.name, "force_demand_n") in rows and all(r["max_abs"] > 0 for r in c["differences"])


def test_a_real_time_rehearsal_reports_its_deadlines_and_what_differs(recorded):
    """Item 1 in real time, with a changed gain: the first divergence (topic, time, field, the
    recorded and the new value, each as its bag has it) and the distribution of the differences
    are reported; upstream of the change nothing differs, on the wall clock too."""
    runs, bag = recorded
    rc, out, err, new, s = runs.rehearse(bag, "controller.kp_kn_m=2500", name="rt", mode="realtime")
    assert rc in (0, 4), out + err  # (4: this machine missed more deadlines than allowed - reported, not hidden)
    rt = s["realtime"]
    assert rt["steps"] == s["steps"] == 120 and (rc == 0) == (rt["held"] and not s["recording"]["dropped"])
    assert s["exit"]["code"] == rc and not s["exact"]  # (in real time a difference is no divergence: no exit 5)
    assert s["fed"]["identical"]
    # the estimator takes one input: the same inputs give the same outputs, on the wall clock too
    # (a message lost on the way would be named as missing)
    for t in (T.ESTIMATE.name, T.ESTIMATOR_STATE.name):
        tc = s["outputs"]["topics"][t]
        assert tc["differing"] == 0 and tc["missing"] == tc["extra"] == 0, (t, tc)
    # the allocator's gain changed: its setpoints differ first, each value as the two bags hold it
    c = s["outputs"]
    f = c["first_divergence"]
    assert f["topic"] == T.SETPOINTS.name and f["field"] == "force_demand_n", f
    assert f["recorded"] == value_at(bag, T.SETPOINTS.name, f["t_s"], "force_demand_n")
    assert f["new"] == value_at(new, T.SETPOINTS.name, f["t_s"], "force_demand_n")
    row = next(r for r in c["differences"] if (r["topic"], r["field"]) == (T.SETPOINTS.name, "force_demand_n"))
    assert 0 < row["differing"] <= row["compared"] and 0 <= row["p50_abs"] <= row["p99_abs"] <= row["max_abs"], row
    assert row["max_abs"] > 0 and "first divergence" in out and "p99 |d|" in out
    assert ("real time held" in out) or ("DEADLINES missed" in out)
    assert json.loads((new / "stats" / "source.json").read_text())["realtime"]["steps"] == 120
    # the source measures the stack's latency as the plant does: state out -> each valve's state back
    assert 4 * 120 <= rt["input_latency_ms"]["n"] <= 4 * 121 and set(rt["latency_ms"]) >= {"estimator", "valve_aft_2"}
    assert "latency   state -> valve" in out
