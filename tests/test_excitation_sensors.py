"""Excitation models and sensor models."""

import numpy as np
import pytest

from sim_nodes.models.excitation import bichromatic, jonswap, jonswap_spectrum, regular
from sim_nodes.models.sensors import PositionSensor, TensionSensor


def test_regular_and_bichromatic_forces():
    r = regular(1e6, 0.63, 0.0)
    assert r.force_n(1.0) == pytest.approx(1e6 * np.sin(0.63))
    b = bichromatic([5e6, 10e6], [0.3, 0.63], 0.0)
    t = 7.3
    assert b.force_n(t) == pytest.approx(5e6 * np.sin(0.3 * t) + 10e6 * np.sin(0.63 * t))
    ts = np.linspace(0, 50, 11)
    assert np.allclose(b.force_array_n(ts), [b.force_n(x) for x in ts])


def test_jonswap_has_requested_hs_and_design_force_scaling():
    hs, tp = 2.0, 10.0
    exc = jonswap(hs, tp, 3.3, 25e6 / (hs / 2), 0.0, seed=3)
    # sum of component variances a_i^2 / 2 = m0 = (Hs/4)^2, so force std = F/(Hs/2) * Hs/4
    force_var = np.sum(np.asarray(exc.amplitudes_n) ** 2) / 2
    assert np.sqrt(force_var) == pytest.approx(25e6 / (hs / 2) * hs / 4, rel=1e-9)
    t = np.arange(0, 3600, 0.5)
    f = exc.force_array_n(t)
    assert np.std(f) == pytest.approx(25e6 / (hs / 2) * hs / 4, rel=0.1)  # over one hour of record
    # peak of the spectrum at the peak frequency
    w = np.linspace(0.2, 2.0, 2000)
    assert w[np.argmax(jonswap_spectrum(w, hs, tp, 3.3))] == pytest.approx(2 * np.pi / tp, abs=0.01)


def test_jonswap_is_seeded():
    a = jonswap(2.0, 10.0, 3.3, 1e7, 0.0, seed=1)
    b = jonswap(2.0, 10.0, 3.3, 1e7, 0.0, seed=1)
    c = jonswap(2.0, 10.0, 3.3, 1e7, 0.0, seed=2)
    assert a.force_n(123.4) == b.force_n(123.4) != c.force_n(123.4)


def test_position_sensor_noise_rate_dropouts_and_determinism():
    s = PositionSensor(noise_m=0.01, decimation=5, dropout_probability=0.2, seed=7)
    samples = [s.sample(k, 1.0, -2.0) for k in range(20000)]
    on_rate = [x for k, x in enumerate(samples) if k % 5 == 0]
    assert not any(x.valid for k, x in enumerate(samples) if k % 5 != 0)
    valid = [x for x in on_rate if x.valid]
    assert len(valid) / len(on_rate) == pytest.approx(0.8, abs=0.02)
    ex = np.array([x.x_m for x in valid]) - 1.0
    assert np.std(ex) == pytest.approx(0.01, rel=0.05)
    assert abs(np.mean(ex)) < 0.001
    # the same (seed, step) always gives the same sample, whatever was asked before
    assert s.sample(1235, 1.0, -2.0) == samples[1235]


def test_tension_sensor_never_negative():
    t = TensionSensor(noise_n=1e3, seed=1)
    out = t.sample(3, np.array([0.0, 0.0, 1e6]))
    assert (out >= 0).all() and out[2] != 1e6
