"""Validation refuses before any process starts (issue 10 item 6): every finding of the issue as a
case (exit 2, the message names the key or the problem, no bag directory made), and a
property-based test (hypothesis) feeding random documents and --set values to the loader: a
Scenario or a ScenarioError, never another exception. No DDS: nothing is started."""

import subprocess

import pytest
import yaml
from conftest import HMR, REPO, SCENARIOS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hmr import scenario
from hmr.safeyaml import MAX_DEPTH
from hmr.scenario import ScenarioError

STANDARD = SCENARIOS / "standard_sway.yaml"
IDEAL = SCENARIOS / "line_tension_ideal_surge.yaml"


def hmr(*args, timeout=60):
    return subprocess.run(HMR + list(args), capture_output=True, text=True, cwd=REPO, timeout=timeout)


@pytest.mark.parametrize(
    "path,sets,key",
    [
        (STANDARD, ["duration_s=1e300"], "duration_s"),
        (STANDARD, ["exchange_rate_hz=1e300"], "exchange_rate_hz"),
        (STANDARD, ["seed=100000000000000000000000"], "seed"),
        (STANDARD, ["excitation.type=jonswap", "excitation.tp_s=0.001"], "excitation.tp_s"),
        (IDEAL, ["actuators.front=5000"], "actuators.front"),
        (STANDARD, ["duration_s=1e6", "exchange_rate_hz=1000"], "exchange steps"),
        (STANDARD, ["plant.mass_t=*x"], "alias"),
    ],
)
def test_numbers_beyond_what_the_nodes_and_the_physics_accept_are_refused(tmp_path, path, sets, key):
    bag = tmp_path / "never"
    r = hmr("run", str(path), "--bag", str(bag), *[a for s in sets for a in ("--set", s)])
    assert r.returncode == 2, r.stderr
    assert key in r.stderr and "Traceback" not in r.stderr
    assert not bag.exists()


@pytest.mark.parametrize("domain", ["-1", "300", "seven"])
def test_a_domain_id_fast_dds_cannot_map_is_refused(tmp_path, domain):
    r = hmr("run", str(STANDARD), "--bag", str(tmp_path / "never"), "--domain-id", domain)
    assert r.returncode == 2 and "--domain-id" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "never").exists()


def test_a_domain_id_held_by_another_run_is_refused_by_name(tmp_path):
    from hmr_runtime.dds import DomainLease

    lease = DomainLease()  # as a live run holds it
    try:
        r = hmr("run", str(STANDARD), "--bag", str(tmp_path / "b"), "--domain-id", str(lease.domain_id))
        assert r.returncode == 2 and f"ROS_DOMAIN_ID {lease.domain_id} is in use" in r.stderr
        assert "Traceback" not in r.stderr
    finally:
        lease.release()


DEEP = "a: " + "[" * 5000 + "]" * 5000 + "\n"
BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
    for p, c in zip("abcdefgh", "bcdefghi", strict=True)
)


@pytest.mark.parametrize(
    "content,problem",
    [
        (b"", "empty"),
        (b"[]\n", "mapping"),
        (b"false\n", "mapping"),
        (b"system: standard\nsystem: clamping\n", "given twice"),
        (b"system: standard\nplant:\n  mass_t: 1\n  mass_t: 2\n", "given twice"),
        (bytes(range(256)) * 4, "not UTF-8"),
        (b"system: standard\x00\n", "NUL"),
        (DEEP.encode(), f"deeper than {MAX_DEPTH}"),
        (BOMB.encode(), "aliases"),
        (b"system: [unclosed\n", "not valid YAML"),
        # found by a review after the first pass
        (b"plant:\n  mass_t: 1" + b"0" * 400 + b"\n", "too large"),
        (b"seed: " + b"9" * 5000 + b"\n", "not a usable value"),
        (b"name: " + b"a" * 200 + b"\n", "at most 100"),
        (b"plant:\n  mass_t: 5\nplant.mass_t: 6\n", "given twice"),
        (b"plant:\n  mass_t: 1.0e-300\n", "plant.mass_t"),
        (b"lockstep:\n  timeout_s: 1.0e300\n", "lockstep.timeout_s"),
        (b"system: clamping\nclamping:\n  open_diameter_m: 1.5\n", "clamping.open_diameter_m"),
    ],
)
def test_malformed_files_are_refused_with_exit_2_and_no_traceback(tmp_path, content, problem):
    f = tmp_path / "s.yaml"
    f.write_bytes(content)
    r = hmr("check", str(f))
    assert r.returncode == 2, (r.stdout[-500:], r.stderr[-2000:])
    assert problem in r.stderr and "Traceback" not in r.stderr


def test_numbers_in_exponent_form_are_numbers(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("system: standard\nduration_s: 3e2\nexcitation:\n  amplitude_kn: 2.5E4\n")
    sc = scenario.load(f, ["seed=7", "plant.line_pretension_kn=1e3"])
    assert sc["duration_s"] == 300.0 and sc["excitation.amplitude_kn"] == 25000.0
    assert sc["plant.line_pretension_kn"] == 1000.0 and sc["seed"] == 7


# --- random input ---------------------------------------------------------------------------

KEYS = sorted(scenario.SCHEMA) + ["no_such.key", "plant", "excitation"]
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)
documents = st.dictionaries(st.sampled_from(KEYS), values, max_size=6)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=documents)
def test_any_document_gives_a_scenario_or_a_scenario_error(doc):
    try:
        sc = scenario.validate(doc)
    except ScenarioError as e:
        assert str(e)  # it says what is wrong
    else:
        assert isinstance(sc, scenario.Scenario) and set(sc.values) == set(scenario.SCHEMA)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=st.one_of(st.text(max_size=200), st.builds(lambda d: yaml.safe_dump(d), documents)))
def test_any_file_gives_a_scenario_or_a_scenario_error(tmp_path_factory, text):
    f = tmp_path_factory.mktemp("h") / "s.yaml"
    f.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        sc = scenario.load(f)
    except ScenarioError as e:
        assert str(e)  # it says what is wrong
    else:
        assert isinstance(sc, scenario.Scenario)


@settings(max_examples=300, deadline=None)
@given(key=st.sampled_from(KEYS), raw=st.text(max_size=40))
def test_any_set_value_gives_a_scenario_or_a_scenario_error(key, raw):
    try:
        sc = scenario.load(STANDARD, [f"{key}={raw}"])
    except ScenarioError as e:
        assert str(e)  # it says what is wrong
    else:
        assert isinstance(sc, scenario.Scenario)


def test_a_name_that_looks_like_a_number_survives_the_round_trip_through_the_bag(tmp_path):
    f = tmp_path / "1e3.yaml"
    f.write_text("system: standard\ndescription: '2e5'\n")
    sc = scenario.load(f)
    assert sc.name == "1e3" and sc["description"] == "2e5"
    again = tmp_path / "again.yaml"
    again.write_text(sc.to_yaml())  # as the launcher writes the bag's scenario.yaml
    back = scenario.load(again)
    assert back.name == "1e3" and back["description"] == "2e5" and back.values == sc.values
