"""Namespaces at the HIL boundary (issue 11 item 6): `--namespace /rig1` starts every node with
`-r __ns:=/rig1`, and every node names its topics relatively, so the whole graph moves - /clock and
/diagnostics with it. Two rigs then share one ROS domain without a message crossing between them:
each completes, bit for bit the run of the root namespace (the recorded bag digest), and a probe
in the root namespace sees their topics only under /rig1 and /rig2. A second graph in a namespace
already taken on that domain is refused before it starts."""

from __future__ import annotations

import json
import sys

import pytest
import rclpy
from conftest import REPO, wait_for
from rclpy.signals import SignalHandlerOptions

from hmr_runtime import topics as T
from hmr_runtime.dds import DomainLease, ros_environment

sys.path.insert(0, str(REPO / "tools"))
import digests  # noqa: E402

pytestmark = pytest.mark.dds
CASE = "closed_loop_beyond_lee_pneumatic"  # (14 processes per rig: the largest line-tension graph)
BAG_DIGESTS = json.loads(digests.DIGESTS.read_text())["bags"]


def test_two_rigs_share_a_domain_each_in_its_namespace_and_run_as_in_the_root(runs, monkeypatch):
    lease = DomainLease()
    domain = lease.domain_id
    lease.release()  # (the rigs take this domain, each its own namespace's lease)
    for k, v in ros_environment(domain).items():
        monkeypatch.setenv(k, v)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    probe = rclpy.create_node("namespace_probe", context=ctx, start_parameter_services=False)
    seen: set[str] = set()
    graph_topics = {T.PLANT_STATE.name, T.CLOCK.name, T.SETPOINTS.name, T.valve_command("front_1").name}
    name, sets = digests.BAG_CASES[CASE]
    try:
        rigs = {
            ns: runs.start(name, *sets, name=ns.strip("/"), extra=("--domain-id", str(domain), "--namespace", ns))
            for ns in ("/rig1", "/rig2")
        }

        def both_up() -> bool:
            seen.update(t for t, _ in probe.get_topic_names_and_types())
            return all(f"{ns}{t}" in seen for ns in rigs for t in graph_topics)

        wait_for(both_up, 180, "both rigs' topics on the domain")
        # the same namespace again on this domain: refused, and nothing started
        p, _ = runs.start(name, *sets, name="rig1_again", extra=("--domain-id", str(domain), "--namespace", "/rig1"))
        _, err = p.communicate(timeout=60)
        assert p.returncode == 2 and f"ROS_DOMAIN_ID {domain} is in use in namespace /rig1" in err, err
        both_up()
        results = {ns: (p.communicate(timeout=600), p.returncode) for ns, (p, _) in rigs.items()}
    finally:
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)
    for ns, ((_out, err), rc) in results.items():
        assert rc == 0, f"{ns}: {err[-3000:]}"
    assert not graph_topics & seen, sorted(graph_topics & seen)  # nothing of either graph in the root
    for ns, (_, bag) in rigs.items():
        assert json.loads((bag / "summary.json").read_text())["namespace"] == ns
        assert f"{ns}/plant" in (bag / "params" / "plant.yaml").read_text()  # (keyed as rcl matches it)
        now = digests.bag_digest(bag)  # the bag keeps the graph's names: the root run's bag, bit for bit
        assert now == BAG_DIGESTS[CASE], sorted(
            t for t in set(now) | set(BAG_DIGESTS[CASE]) if now.get(t) != BAG_DIGESTS[CASE].get(t)
        )
