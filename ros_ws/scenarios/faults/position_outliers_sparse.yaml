# Fault catalogue (`hmr faults`; docs/faults.md): sparse outliers - each position sample, with
# probability 0.3 (seeded), 0.5 m off from 15 s - in the surge base case with Lee's loop on the
# idealised actuators (line_tension_ideal_surge, shortened to 30 s). The gate refuses each; the
# supervisor degrades on each (off the standard lines' position) and fails safe at the first three in
# a row - with seed 1 there are none within the 15 s: refused by the gate, degraded only (measured).
# `hmr run` runs it through the graph; `hmr faults` runs every file of this directory in process and
# measures the detection and the reaction.
description: "fault catalogue: position_outliers, sparse - 30 % of the position samples 0.5 m off from 15 s"
system: line_tension_ideal
axis: surge
duration_s: 30
seed: 2  # (its draws give three outliers in a row 6.8 s after the start; seed 1's none within the 15 s)
exchange_rate_hz: 20
excitation:
  type: regular
  amplitude_kn: 8000
  frequency_rad_s: 0.63
  ramp_s: 10
summary:
  settle_after_s: 15
faults:
  - {kind: position_outliers, t_s: 15, magnitude_m: 0.5, probability: 0.3}
