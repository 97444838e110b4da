# Fault catalogue (`hmr faults`; docs/faults.md): the supply line from the pressure bank (2 m3 of
# accumulators, a 2 MW pump: the closed-loop table's bank) is lost at 15 s - the cylinders' valves at
# 50 bar, the bank isolated - in the surge base case with Lee's loop on the thesis's hydraulic
# cylinders (line_tension_surge_hydraulic, shortened to 30 s). `hmr run` runs it through the graph;
# `hmr faults` runs every file of this directory in process and measures the detection and the
# reaction.
description: "fault catalogue: supply_loss - the supply line from the 2 m3 pressure bank lost at 15 s (the cylinders at 50 bar)"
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
bank:
  volume_m3: 2
  pump_power_mw: 2
summary:
  settle_after_s: 15
faults:
  - {kind: supply_loss, t_s: 15, pressure_bar: 50}
