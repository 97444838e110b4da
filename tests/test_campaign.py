"""`hmr campaign`: a Monte Carlo campaign of JONSWAP seas through the in-process run, on Dask and
without it; the statistics follow from the runs, bad input stops before anything runs."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hmr import campaign
from hmr.cli import main

SCENARIOS = Path(__file__).resolve().parents[1] / "ros_ws" / "scenarios"
SURGE = str(SCENARIOS / "standard_surge.yaml")
SHORT = ["--set", "duration_s=60", "--set", "summary.settle_after_s=30", "--tp", "10", "--seeds", "2", "--quiet"]


def _campaign(out: Path, *extra: str) -> tuple[int, dict]:
    rc = main(["campaign", SURGE, *SHORT, "--out", str(out), *extra])
    return rc, json.loads((out / "campaign.json").read_text())


@pytest.fixture(scope="module")
def on_dask(tmp_path_factory):
    """2 seeds x 1 sea state on a LocalCluster of one worker process."""
    return _campaign(tmp_path_factory.mktemp("dask"), "--hs", "2", "--workers", "1")


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    """2 seeds x 2 sea states (Hs 2 and 2.5 m) in the test process, no Dask."""
    out = tmp_path_factory.mktemp("local")
    return (out, *_campaign(out, "--hs", "2,2.5", "--workers", "0"))


def test_wilson_interval_known_values():
    lo, hi = campaign.wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(3.8415 / 13.8415, abs=1e-4)  # z^2 / (n + z^2)
    lo, hi = campaign.wilson(5, 10)
    assert (lo, hi) == (pytest.approx(0.2366, abs=1e-4), pytest.approx(0.7634, abs=1e-4))
    lo, hi = campaign.wilson(10, 10)
    assert lo == pytest.approx(10 / 13.8415, abs=1e-4) and hi == 1.0


def test_run_metrics_windows_lines_and_power():
    """Motion over t >= settle_after_s only; tension per line in kN; power summed over actuators, MW."""
    t = np.arange(11.0)
    x = np.array([0.9, -0.9, 0, 0, 0, 0.1, -0.2, 0.1, 0.0, 0.0, 0.0])  # the 0.9 before t = 5 is ignored
    tensions = np.zeros((11, 2))
    tensions[3, 1] = 3.0e6
    power = np.zeros((11, 2))
    power[6] = [1.0e6, 2.0e6]
    sc = {"summary.settle_after_s": 5.0, "actuators.lines_per_actuator": 2}
    m = campaign.run_metrics(sc, SimpleNamespace(t_s=t, x_m=x, tensions_n=tensions, power_w=power))
    assert m["settled_max_abs_x_m"] == pytest.approx(0.2)
    assert m["settled_rms_x_m"] == pytest.approx(math.sqrt((0.01 + 0.04 + 0.01) / 6))
    assert m["max_line_tension_kn"] == pytest.approx(1500.0)
    assert m["peak_power_mw"] == pytest.approx(3.0) and m["mean_power_mw"] == pytest.approx(3.0 / 11)
    empty = np.zeros((11, 0))
    none = campaign.run_metrics(sc, SimpleNamespace(t_s=t, x_m=x, tensions_n=empty, power_w=empty))
    assert none["max_line_tension_kn"] is None and none["peak_power_mw"] is None and none["mean_power_mw"] is None
    idle = campaign.run_metrics(sc, SimpleNamespace(t_s=t, x_m=x, tensions_n=tensions, power_w=np.zeros((11, 2))))
    assert idle["peak_power_mw"] is None, "all-zero power is 'not modelled' (the idealised stand-in), not 0 MW"


def test_default_campaign_is_at_least_50_runs_of_the_standard_system_and_both_controllers():
    cases = campaign.plan(
        campaign.default_scenarios(),
        campaign.DEFAULT_HS_M,
        campaign.DEFAULT_TP_S,
        campaign.DEFAULT_GAMMA,
        campaign.DEFAULT_SEEDS,
    )
    assert len(cases) * campaign.DEFAULT_SEEDS >= 50
    assert {"standard", "line_tension"} <= {c.system for c in cases}
    assert {"closed_loop_lee_hydraulic_jonswap", "closed_loop_beyond_lee_hydraulic_jonswap"} <= {c.name for c in cases}
    assert all("excitation.type=jonswap" in c.overrides for c in cases)


def _check_case_statistics(doc: dict) -> None:
    """Every case's statistics recomputed from its runs in campaign.json."""
    for case in doc["cases"]:
        runs = [r for r in doc["runs"] if r["case"] == case["case"]]
        assert all(r["error"] is None for r in runs)
        mx = [r["settled_max_abs_x_m"] for r in runs]
        assert case["n_runs"] == len(runs) == 2 and case["n_failed"] == 0
        assert case["max_x_mean_m"] == pytest.approx(np.mean(mx), rel=1e-12)
        assert case["max_x_median_m"] == pytest.approx(np.median(mx), rel=1e-12)
        assert case["max_x_p90_m"] == pytest.approx(np.percentile(mx, 90), rel=1e-12)
        assert case["max_x_max_m"] == max(mx)
        k = sum(v > case["limit_m"] for v in mx)
        assert case["limit_m"] == 0.15 and case["n_exceed"] == k
        assert 0.0 <= case["p_exceed"] <= 1.0 and case["p_exceed"] == k / len(mx)
        assert 0.0 <= case["p_exceed_lo"] <= case["p_exceed"] <= case["p_exceed_hi"] <= 1.0
        assert (case["p_exceed_lo"], case["p_exceed_hi"]) == pytest.approx(campaign.wilson(k, len(mx)))
        assert case["max_line_tension_kn"] is None and case["peak_power_mw"] is None  # standard lines: no actuators
        assert {r["hs_m"] for r in runs} == {case["hs_m"]} and sorted(r["seed"] for r in runs) == [1, 2]


def test_dask_campaign_runs_in_worker_processes_and_its_statistics_follow_from_the_runs(on_dask):
    rc, doc = on_dask
    assert rc == 0
    assert len(doc["runs"]) == 2 and len(doc["cases"]) == 1
    assert all(r["pid"] != os.getpid() for r in doc["runs"]), "the runs went to a Dask worker process"
    assert doc["campaign"]["workers"] == 1 and doc["campaign"]["n_failed"] == 0
    _check_case_statistics(doc)


def test_in_process_campaign_writes_every_file_and_prints_one_row_per_case(in_process, capsys):
    out, rc, doc = in_process
    assert rc == 0
    _check_case_statistics(doc)
    assert all(r["pid"] == os.getpid() for r in doc["runs"])
    for name in ("campaign.json", "campaign.csv", "campaign_runs.csv"):
        assert (out / name).stat().st_size > 0
    for name in ("campaign_max_motion.png", "campaign_exceedance.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len((out / "campaign.csv").read_text().splitlines()) == 1 + 2
    assert len((out / "campaign_runs.csv").read_text().splitlines()) == 1 + 4
    table = campaign.format_table(doc["cases"])
    assert len(table.splitlines()) == 2 + 2 and table.count("standard_surge") == 2


def test_seeds_change_the_sea_and_the_same_seed_repeats_exactly(on_dask, in_process):
    """Different seeds: different maxima. Seed 1 at Hs 2 m on the Dask worker and here: the same numbers."""
    _, doc = on_dask
    _, _, local = in_process
    by_seed = {r["seed"]: r for r in doc["runs"]}
    assert by_seed[1]["settled_max_abs_x_m"] != by_seed[2]["settled_max_abs_x_m"]
    here = {r["seed"]: r for r in local["runs"] if r["hs_m"] == 2.0}
    for seed in (1, 2):
        for key in ("settled_max_abs_x_m", "settled_rms_x_m"):
            assert here[seed][key] == by_seed[seed][key]


def test_force_grows_with_hs_and_the_standard_system_responds_linearly(in_process):
    """Same seed, same phases: Hs 2.5 m is 1.25 x the force of Hs 2 m; the standard lines stay taut
    (linear), so the settled max and RMS scale by 1.25 too (up to the integrator's tolerance)."""
    _, _, doc = in_process
    for seed in (1, 2):
        r = {run["hs_m"]: run for run in doc["runs"] if run["seed"] == seed}
        for key in ("settled_max_abs_x_m", "settled_rms_x_m"):
            assert r[2.5][key] / r[2.0][key] == pytest.approx(1.25, rel=0.01)


@pytest.mark.parametrize(
    "scenarios, bad",
    [
        ([SURGE], ["--set", "excitation.gamma=20"]),  # out of range (1 .. 10)
        ([SURGE], ["--set", "excitation.nonsense=1"]),  # unknown key
        ([SURGE], ["--set", "seed=3"]),  # the campaign sets it
        ([SURGE], ["--set", "duration_s=100", "--set", "summary.settle_after_s=100"]),  # inconsistent
        ([SURGE], ["--seeds", "0"]),
        ([SURGE], ["--workers", "-1"]),
        ([SURGE, str(SCENARIOS / "no_such_scenario.yaml")], []),  # the first is fine: still nothing runs
    ],
)
def test_bad_input_exits_2_before_any_run(scenarios, bad, tmp_path, monkeypatch, capsys):
    def no_run(*a, **kw):
        raise AssertionError("nothing may run before every input is validated")

    monkeypatch.setattr(campaign, "execute", no_run)
    monkeypatch.setattr(campaign, "run_one", no_run)
    monkeypatch.setattr("distributed.LocalCluster", no_run)
    out = tmp_path / "out"
    rc = main(["campaign", *scenarios, "--hs", "2", "--tp", "10", "--workers", "1", "--out", str(out), *bad])
    assert rc == 2
    assert "invalid scenario" in capsys.readouterr().err
    assert not out.exists()


def test_a_bad_grid_is_an_argument_error():
    with pytest.raises(SystemExit) as e:
        main(["campaign", SURGE, "--hs", "2,abc"])
    assert e.value.code == 2
