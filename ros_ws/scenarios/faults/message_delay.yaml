# Fault catalogue (`hmr faults`; docs/faults.md): the load cells' readings (/sensors/line_tensions) reach every
# subscriber 0.25 s late for 5 s from 15 s, in the surge base case with Lee's
# loop on the idealised actuators (line_tension_ideal_surge, shortened to 30 s). `hmr run` runs it
# through the graph; `hmr faults` runs every file of this directory in process and measures the
# detection and the reaction.
description: "fault catalogue: message_delay - the load cells' readings 0.25 s late for 5 s from 15 s"
system: line_tension_ideal
axis: surge
duration_s: 30
seed: 1
exchange_rate_hz: 20
excitation:
  type: regular
  amplitude_kn: 8000
  frequency_rad_s: 0.63
  ramp_s: 10
summary:
  settle_after_s: 15
faults:
  - {kind: message_delay, t_s: 15, duration_s: 5, topic: /sensors/line_tensions, delay_s: 0.25}
