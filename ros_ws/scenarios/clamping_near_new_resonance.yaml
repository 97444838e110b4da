# Clamping system near the natural frequency the devices give while the valves close (thesis 4.5):
# 5,000 kN at 0.3 rad/s. Thesis: +84 % at the start, then below 0.15 m.
description: clamping system, 5,000 kN at 0.3 rad/s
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
  amplitude_kn: 5000
  frequency_rad_s: 0.3
  ramp_s: 100
clamping:
  devices_per_side: 5
summary:
  settle_after_s: 800
