# The surge base case with Lee's active tension control driving the thesis's physical Line tension
# actuators (ch. 5, Figure 5-1): four pneumatic (nitrogen) cylinders (bore 0.5 m, rod 0.1 m, stroke 2 m,
# 300 bar supply, 3-way valves of 0.1 m with a 0.5 s spool lag), two front on 2 x 58 m Dyneema
# lines, two aft on 2 x 35 m; the standard lines stay in place.
description: surge base case, active tension control, pneumatic line tension actuators
system: line_tension
axis: surge
duration_s: 300
seed: 1
# The force loop needs a fast exchange: with the 0.5 s spool lag, the thesis's P loop tracks
# a 1,500 kN sinusoid to ~27 kN RMS at 100 Hz but ~136 kN at 20 Hz (hmr study tension-tracking).
exchange_rate_hz: 100
excitation:
  type: regular
  amplitude_kn: 8000
  frequency_rad_s: 0.63
  ramp_s: 60
actuators:
  medium: pneumatic
  controller: p
  force_kp_m_per_n: 1.0e-5
summary:
  settle_after_s: 160
