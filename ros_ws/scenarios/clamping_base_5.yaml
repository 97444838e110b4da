# Clamping system, base case (thesis 4.5; SPEC 3): sway, the design force 25,000 kN at 0.63 rad/s,
# 5 damping devices per side, fenders pre-compressed 0.1 m. The control valves are open (0.05 m)
# until 100 s and close linearly until 700 s (Figure 4-19); from then on the clamp is stiff.
# Thesis: motion +18 % at the start, below 0.15 m once closed, device force ~10,000 kN.
# Compare with the standard system: --set system=standard
description: clamping system base case, 5 devices per side
system: clamping
axis: sway
duration_s: 1000
seed: 1
# 20 Hz exchange: the plant integrates the stiff device dynamics internally (adaptive steps);
# the clamp valve command changes slowly (a 600 s ramp).
exchange_rate_hz: 20
plant:
  mass_t: 78000         # 158,000 t with the added mass, as the clamping chapter uses
  added_mass_t: 80000
excitation:
  type: regular
  amplitude_kn: 25000
  frequency_rad_s: 0.63
  ramp_s: 100
clamping:
  devices_per_side: 5
  fender_precompression_m: 0.1
summary:
  settle_after_s: 800
