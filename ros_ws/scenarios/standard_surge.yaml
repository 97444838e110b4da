# Base case, surge (SPEC 2; thesis 2.4, B.3): the standard cargo handling system (4,000 kN/m)
# against the design wave force 8,000 kN at 0.63 rad/s. Closed form (B-3): 0.266 m.
description: standard cargo handling system, surge, design regular wave
system: standard
axis: surge
duration_s: 300
seed: 1
excitation:
  type: regular
  amplitude_kn: 8000
  frequency_rad_s: 0.63
  ramp_s: 60
summary:
  settle_after_s: 160
