# Clamping system near the standard system's natural frequency (thesis 4.5): 1,000 kN at 0.1 rad/s
# (the standard lines resonate at ~0.085 rad/s). Thesis: the standard system beats the clamp early
# on; with the devices the motion ends at most 0.1 m (-97 %).
description: clamping system, 1,000 kN at 0.1 rad/s
system: clamping
axis: sway
duration_s: 1000
seed: 1
exchange_rate_hz: 20
plant:
  mass_t: 78000
  added_mass_t: 80000
excitation:
  type: regular
  amplitude_kn: 1000
  frequency_rad_s: 0.1
  ramp_s: 100
clamping:
  devices_per_side: 5
summary:
  settle_after_s: 800
