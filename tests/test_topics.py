"""The topic contract (hmr_runtime.topics) is the only place a topic name is written, and the node
specs of every shipped scenario keep to it: who publishes and who subscribes."""

import re

import pytest
from conftest import REPO, SCENARIOS

from hmr import graph, scenario
from hmr_runtime import topics as T

SOURCES = [
    p
    for d in ("runtime", "sim_nodes", "control_nodes", "hmr", "tools", "bench", "tests")
    for p in (REPO / d).rglob("*.py")
    if ".venv" not in p.parts and "build" not in p.parts
]


def test_no_topic_name_is_typed_outside_the_contract():
    names = {c.topic.name.split("{id}")[0] for c in T.CONTRACT}
    pattern = re.compile(
        "|".join(re.escape(f'{q}{n}') for n in sorted(names) for q in "\"'")
        + r"|f[\"']/(actuators|valves|clamp_valves)/\{"
    )
    offenders = []
    for p in SOURCES:
        if p == REPO / "runtime" / "hmr_runtime" / "topics.py":
            continue
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if pattern.search(line):
                offenders.append(f"{p.relative_to(REPO)}:{i}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


@pytest.mark.parametrize("name", sorted(p.name for p in SCENARIOS.glob("*.yaml")))
def test_every_node_spec_keeps_to_the_contract(name):
    for spec in graph.node_specs(scenario.load(SCENARIOS / name)):
        kind = T.kind_of(spec.name)
        for t in spec.publishes:
            c = T.contract_for(t.name)
            assert kind in c.publisher, f"{spec.name} publishes {t.name}, the contract says {c.publisher}"
            assert t.type == c.topic.type
        for t in spec.subscribes:
            c = T.contract_for(t.name)
            assert kind in c.subscribers, f"{spec.name} subscribes {t.name}, the contract says {c.subscribers}"
            assert t.type == c.topic.type
        if spec.answer is not None:
            assert spec.answer in spec.publishes


def test_per_id_topics_match_their_pattern_only():
    assert T.contract_for(T.valve_state("front_1").name).topic.name == T.VALVE_STATE
    with pytest.raises(KeyError, match="not in the contract"):
        T.contract_for(T.valve_state("front_1/extra").name)
    with pytest.raises(KeyError):
        T.contract_for("/sim/unknown")
