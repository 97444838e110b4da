# Base case, sway (SPEC 2; thesis 2.4, B.3): the standard cargo handling system (tugger winch lines,
# 1,150 kN/m) against the design wave force 25,000 kN at 0.63 rad/s (Tp = 10 s).
# Closed form (B-3): 0.405 m steady amplitude, well beyond the 0.15 m limit.
description: standard cargo handling system, sway, design regular wave
system: standard
axis: sway
duration_s: 400
seed: 1
excitation:
  type: regular
  amplitude_kn: 25000
  frequency_rad_s: 0.63
  ramp_s: 100
summary:
  settle_after_s: 200
