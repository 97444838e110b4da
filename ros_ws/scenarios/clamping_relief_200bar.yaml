# Clamping system, base case (25,000 kN at 0.63 rad/s, 5 devices per side) with the pressure
# relief valve opening at 200 bar instead of 300 (thesis 4.5: lower relief -> slower reduction;
# too low -> no reduction).
description: clamping base case, relief valve at 200 bar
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
  amplitude_kn: 25000
  frequency_rad_s: 0.63
  ramp_s: 100
clamping:
  devices_per_side: 5
  relief_bar: 200
summary:
  settle_after_s: 800
