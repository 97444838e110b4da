# Clamping system in a bichromatic sea (thesis 4.5, 'Irregular'): 5,000 kN at 0.3 rad/s plus
# 10,000 kN at 0.63 rad/s. Thesis: below 0.15 m once the valves are closed.
description: clamping system, bichromatic 5,000 kN @ 0.3 + 10,000 kN @ 0.63 rad/s
system: clamping
axis: sway
duration_s: 1000
seed: 1
exchange_rate_hz: 20
plant:
  mass_t: 78000
  added_mass_t: 80000
excitation:
  type: bichromatic
  ramp_s: 100
  components:
    - {amplitude_kn: 5000, frequency_rad_s: 0.3}
    - {amplitude_kn: 10000, frequency_rad_s: 0.63}
clamping:
  devices_per_side: 5
summary:
  settle_after_s: 800
