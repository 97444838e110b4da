"""The fire rule of the multi-input nodes (hmr_runtime.join.StampJoin), without DDS."""

import pytest

from hmr_runtime.join import StampJoin


def test_fires_once_both_inputs_of_a_step_are_in_whatever_their_order():
    j = StampJoin(["setpoint", "measured"])
    assert j.put("measured", 10, 1.0) == []
    assert j.put("setpoint", 10, 2.0) == [(10, {"measured": 1.0, "setpoint": 2.0})]
    assert j.put("setpoint", 20, 3.0) == []
    assert j.put("measured", 20, 4.0) == [(20, {"setpoint": 3.0, "measured": 4.0})]
    assert len(j) == 0


def test_steps_come_out_in_stamp_order_each_once():
    j = StampJoin(["a", "b"])
    j.put("a", 30, "a30")
    j.put("a", 20, "a20")
    assert j.put("b", 20, "b20") == [(20, {"a": "a20", "b": "b20"})]
    assert j.put("b", 30, "b30") == [(30, {"a": "a30", "b": "b30"})]
    assert j.put("a", 30, "again") == [] and j.put("b", 30, "again") == []  # never twice


def test_an_incomplete_older_step_is_dropped_when_a_newer_one_comes_out():
    j = StampJoin(["a", "b"])
    j.put("a", 10, 1)  # its b is lost
    j.put("a", 20, 2)
    assert j.put("b", 20, 3) == [(20, {"a": 2, "b": 3})]
    assert j.dropped == 1 and len(j) == 0
    assert j.put("b", 10, 9) == []  # too late: stays out


def test_a_peer_no_longer_required_completes_what_waited_for_it():
    j = StampJoin(["clock", "status"])
    assert j.put("clock", 10, "c10") == []
    assert j.require(["clock"]) == [(10, {"clock": "c10"})]
    assert j.put("clock", 20, "c20") == [(20, {"clock": "c20"})]


def test_bad_use_is_refused_by_name():
    with pytest.raises(ValueError):
        StampJoin([])
    with pytest.raises(ValueError):
        StampJoin(["a", "a"])
    j = StampJoin(["a", "b"])
    with pytest.raises(KeyError, match="unknown input 'c'"):
        j.put("c", 1, 0)
    with pytest.raises(ValueError):
        j.require(["c"])
