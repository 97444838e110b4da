# Fault catalogue (`hmr faults`; docs/faults.md): the cylinders' supply pressure falls from 300 to
# 50 bar at 15 s (a burst supply line or a tripped power pack), in the surge base case with Lee's
# loop on the thesis's hydraulic cylinders (line_tension_surge_hydraulic, shortened to 30 s). `hmr
# run` runs it through the graph; `hmr faults` runs every file of this directory in process and
# measures the detection and the reaction.
description: "fault catalogue: supply_loss - the hydraulic supply at 50 bar from 15 s"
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
  - {kind: supply_loss, t_s: 15, pressure_bar: 50}
