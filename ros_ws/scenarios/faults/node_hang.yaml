# Fault catalogue (`hmr faults`; docs/faults.md): the allocator hangs at 15 s (takes and answers nothing more), in the surge base case with Lee's
# loop on the idealised actuators (line_tension_ideal_surge, shortened to 30 s). `hmr run` runs it
# through the graph; `hmr faults` runs this one through the DDS graph too (a process to hang) and measures the
# detection and the reaction.
description: "fault catalogue: node_hang - the allocator hangs at 15 s"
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
  - {kind: node_hang, t_s: 15, target: allocator}
lockstep:
  timeout_s: 3  # (the stepper names a node silent this long; default 10 s)
