"""Namespaces (issue 11 item 6), the pure parts: the names a node gives rclpy, which discovered
topics a namespaced recorder takes, the --namespace check, the params file's key, and the domain
lease that lets two rigs share a domain in different namespaces but never in the same one. (The
graphs themselves: tests/dds/test_namespace_graph.py.)"""

from __future__ import annotations

import subprocess

import pytest
import yaml
from conftest import HMR, REPO, SCENARIOS

from hmr import graph, scenario
from hmr.launcher import write_params
from hmr_runtime import dds
from hmr_runtime import topics as T


def test_graph_topics_are_named_relatively_and_discovered_ones_mapped_back():
    assert T.in_namespace(T.PLANT_STATE.name) == T.PLANT_STATE.name[1:]
    assert T.in_namespace("~/pause") == "~/pause"
    assert T.graph_name("/rig1" + T.PLANT_STATE.name, "/rig1") == T.PLANT_STATE.name
    assert T.graph_name("/rig2" + T.PLANT_STATE.name, "/rig1") is None  # another rig's
    assert T.graph_name("/rig10" + T.PLANT_STATE.name, "/rig1") is None  # (a prefix is not a namespace)
    assert T.graph_name("/a/b" + T.CLOCK.name, "/a/b") == T.CLOCK.name
    assert T.graph_name("/rig1" + T.PLANT_STATE.name, "/") == "/rig1" + T.PLANT_STATE.name  # root: all


@pytest.mark.parametrize(
    "ns, why",
    [("rig1", "absolute"), ("/rig 1", "alphanumerics"), ("/a//b", "repeated"), ("/a/", "end with"), ("/1rig", "")],
)
def test_a_bad_namespace_is_refused_naming_it(ns, why):
    with pytest.raises(ValueError, match=why) as e:
        T.check_namespace(ns)
    assert repr(ns) in str(e.value)


def test_hmr_run_refuses_a_bad_namespace_before_anything_starts(tmp_path):
    bag = tmp_path / "bag"
    r = subprocess.run(
        [*HMR, "run", str(SCENARIOS / "standard_sway.yaml"), "--bag", str(bag), "--namespace", "rig1"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert r.returncode == 2 and "--namespace: namespace 'rig1' is not a ROS namespace" in r.stderr, r.stderr
    assert not bag.exists()


def test_a_namespaced_node_s_parameters_are_keyed_by_its_fully_qualified_name(tmp_path):
    spec = graph.node_specs(scenario.load(SCENARIOS / "standard_sway.yaml"))[0]
    write_params(spec, {}, tmp_path / "a.yaml", namespace="/rig1")
    write_params(spec, {}, tmp_path / "b.yaml")
    assert list(yaml.safe_load((tmp_path / "a.yaml").read_text())) == [f"/rig1/{spec.name}"]
    assert list(yaml.safe_load((tmp_path / "b.yaml").read_text())) == [spec.name]


def test_two_namespaces_share_a_given_domain_one_namespace_does_not(tmp_path, monkeypatch):
    monkeypatch.setattr(dds, "LOCK_DIR", tmp_path)
    rig1 = dds.DomainLease(40, "/rig1")
    rig2 = dds.DomainLease(40, "/rig2")
    with pytest.raises(dds.DomainInUse, match="ROS_DOMAIN_ID 40 is in use in namespace /rig1"):
        dds.DomainLease(40, "/rig1")
    with pytest.raises(dds.DomainInUse, match="ROS_DOMAIN_ID 40 is in use by"):
        dds.DomainLease(40)  # the root namespace takes a domain whole (its recorder records all of it)
    root = dds.DomainLease(41)
    with pytest.raises(dds.DomainInUse):
        dds.DomainLease(41, "/rig1")  # (nor a namespaced graph beside it)
    picked = dds.DomainLease()  # a domain picked is held whole: never the one the rigs are on
    assert picked.domain_id != 40
    with pytest.raises(dds.DomainInUse):
        dds.DomainLease(picked.domain_id, "/rig3")
    for lease in (rig1, rig2, root):
        lease.release()
    again = dds.DomainLease(40, "/rig1")  # released: free again
    again.release()
    picked.release()
