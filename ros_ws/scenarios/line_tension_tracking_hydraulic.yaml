# Tension tracking (thesis 5.5, case 1): one hydraulic line tension actuator (front_1, 2 x 58 m
# Dyneema lines) follows a thesis-like demand for actuator 1, F_min + max(0, F_peak sin 0.63 t)
# with F_peak 4,000 kN and F_min 10 kN, while the cargo surges 0.3 m at 0.63 rad/s (farthest from
# the actuator at the demand's peak). Open loop in tension: no Lee controller - the tension demand
# node stands in for the estimator and allocator; the actuator and valve nodes are the real ones.
description: tension tracking, hydraulic actuator 1, thesis-like demand
system: line_tension
axis: surge
duration_s: 60
seed: 1
exchange_rate_hz: 100
actuators:
  medium: hydraulic
  controller: p
  force_kp_m_per_n: 1.0e-5
sensors:
  tension_noise_kn: 0.0
tracking:
  demand: thesis
  f_min_kn: 10
  f_peak_kn: 4000
  frequency_rad_s: 0.63
  cargo_amplitude_m: 0.3
summary:
  settle_after_s: 20
