# Fault catalogue (`hmr faults`; docs/faults.md): front_1's lines part at 18 s, pulling 3.6 MN (lines
# part under load), in the surge base case with Lee's loop on the thesis's hydraulic cylinders
# (line_tension_surge_hydraulic, shortened to 30 s): the rod, free of its lines, is what the force
# loop then drives. `hmr run` runs it through the graph; `hmr faults` runs every file of this
# directory in process and measures the detection and the reaction.
description: "fault catalogue: line_break on the cylinders - front_1's lines part at 18 s, under 3.6 MN"
system: line_tension
axis: surge
duration_s: 30
seed: 1
exchange_rate_hz: 100
excitation:
  type: regular
  amplitude_kn: 8000
  frequency_rad_s: 0.63
  ramp_s: 10
actuators:
  medium: hydraulic
  controller: p
  force_kp_m_per_n: 1.0e-5
summary:
  settle_after_s: 15
faults:
  - {kind: line_break, t_s: 18, target: front_1}
