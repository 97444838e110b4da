"""hmr report: the maximum-response envelope (the figures themselves are checked on a real bag in
tests/dds/test_graph.py)."""

import numpy as np


def test_report_envelope_is_the_max_over_the_last_period():
    from hmr.report import envelope

    t = np.arange(0.0, 100.0, 0.05)
    x = 0.3 * np.sin(0.63 * t) * (t < 50.0)  # rings for 50 s, then rests
    env = envelope(t, x, 2 * np.pi / 0.63)
    period = 2 * np.pi / 0.63
    steady = (t > period) & (t < 50.0)
    assert np.allclose(env[steady], 0.3, atol=0.3 * (1 - np.cos(0.63 * 0.05)) + 1e-12)
    assert (env[t > 50.0 + period + 0.05] == 0.0).all()  # forgets after one window
    assert (np.diff(env[t < period / 4]) >= 0).all()  # rises with the first quarter wave
