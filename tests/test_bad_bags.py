"""Bad bags (issue 10 item 7): a truncated, corrupted, empty, foreign or mismatched bag gives a clear
error and exit 2 from `hmr summary`, `hmr report` and `hmr play` - never a traceback, never a
modified bag (`report` writes its figures only when all of them are made), and `play` refuses
before it starts anything. The good bag is the in-memory graph's messages written with the
recorder's BagWriter (a stand-in for a DDS recording: same topics, types and payloads; no DDS)."""

import subprocess

import pytest
from conftest import HMR, REPO, SCENARIOS
from rclpy.serialization import serialize_message

from hmr import inprocess, scenario
from hmr.recorder.bag import BagWriter, qos_dict
from hmr_runtime.node import type_name
from hmr_runtime.topics import DATA_QOS

QOS = [qos_dict(DATA_QOS)]


def write_bag(bag, name, sets=()):
    sc = scenario.load(SCENARIOS / name, ["duration_s=20", "summary.settle_after_s=10", *sets])
    sent = inprocess.run_graph(sc)
    bag.mkdir()
    (bag / "scenario.yaml").write_text(sc.to_yaml())
    with BagWriter(bag) as w:
        i = 0
        for topic, msgs in sent.items():
            w.add_topic(topic, type_name(type(msgs[0])), QOS)
            for m in msgs:
                i += 1
                w.write(topic, serialize_message(m), i)
    return bag


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    return write_bag(tmp_path_factory.mktemp("good") / "bag", "standard_sway.yaml")


def copy_bag(src, dst):
    subprocess.run(["cp", "-r", str(src), str(dst)], check=True)
    return dst, next(dst.glob("*.mcap"))


def snapshot(bag):
    return sorted((str(p.relative_to(bag)), p.stat().st_size) for p in bag.rglob("*"))


def hmr(*args):
    return subprocess.run(HMR + list(args), capture_output=True, text=True, cwd=REPO, timeout=120)


def test_the_stand_in_bag_is_a_good_one(good):
    r = hmr("summary", str(good))
    assert r.returncode == 0, r.stderr
    assert "relative motion" in r.stdout


def truncate(mcap):
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 6 // 10])


def corrupt(mcap):
    data = bytearray(mcap.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(64)
    mcap.write_bytes(bytes(data))


def empty(mcap):
    mcap.write_bytes(b"")


def foreign(mcap):
    mcap.write_text("this is a shopping list, not an MCAP file\n" * 100)


BREAKS = {"truncated": truncate, "corrupted": corrupt, "empty": empty, "foreign": foreign}


@pytest.mark.parametrize("command", ["summary", "report", "play"])
@pytest.mark.parametrize("kind", sorted(BREAKS))
def test_a_broken_bag_is_refused_clearly_and_left_as_it_was(good, tmp_path, kind, command):
    bag, mcap = copy_bag(good, tmp_path / "bag")
    BREAKS[kind](mcap)
    before = snapshot(bag)
    extra = ["--no-reference"] if command == "report" else []
    r = hmr(command, str(bag), *extra)
    assert r.returncode == 2, (r.stdout[-500:], r.stderr[-2000:])
    assert "Traceback" not in r.stderr and str(mcap.name) in r.stderr
    assert snapshot(bag) == before


@pytest.mark.parametrize("command", ["summary", "report"])
def test_a_bag_whose_scenario_is_another_run_s_is_named_as_such(good, tmp_path, command):
    bag, _ = copy_bag(good, tmp_path / "bag")
    other = scenario.load(SCENARIOS / "line_tension_ideal_surge.yaml", ["duration_s=20", "summary.settle_after_s=10"])
    (bag / "scenario.yaml").write_text(other.to_yaml())
    before = snapshot(bag)
    r = hmr(command, str(bag), *(["--no-reference"] if command == "report" else []))
    assert r.returncode == 2 and "another run's scenario" in r.stderr and "Traceback" not in r.stderr
    assert snapshot(bag) == before


@pytest.mark.parametrize("command", ["summary", "report", "play"])
def test_a_directory_without_a_recording_is_refused(tmp_path, command):
    d = tmp_path / "bag"
    d.mkdir()
    (d / "scenario.yaml").write_text((SCENARIOS / "standard_sway.yaml").read_text())
    r = hmr(command, str(d), *(["--no-reference"] if command == "report" else []))
    assert r.returncode == 2 and "no .mcap file" in r.stderr and "Traceback" not in r.stderr
    assert sorted(p.name for p in d.iterdir()) == ["scenario.yaml"]


def test_a_bag_of_a_run_stopped_before_its_first_step_has_nothing_to_summarise_and_says_so(tmp_path):
    """The launcher summarises whatever a run left: a run stopped at start-up left a bag without a
    single step - its summary says so (a BagError, which the launcher reports as it is), not
    numpy's words for an empty array."""
    from hmr.recorder.bag import BagError
    from hmr.summary import compute
    from hmr_runtime import topics as T

    bag = tmp_path / "bag"
    bag.mkdir()
    with BagWriter(bag) as w:
        w.add_topic(T.RELATIVE_MOTION.name, "nav_msgs/msg/Odometry", QOS)
    sc = scenario.load(SCENARIOS / "standard_sway.yaml")
    with pytest.raises(BagError, match="nothing recorded to summarise - no message on " + T.RELATIVE_MOTION.name):
        compute(bag, sc)
