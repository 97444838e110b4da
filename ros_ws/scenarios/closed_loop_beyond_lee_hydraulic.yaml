# The surge base case (8,000 kN at 0.63 rad/s) through the complete system with the controller
# beyond Lee (issue 8): at 0.63 rad/s the surge response is mass-dominated (|k - M w^2| = 30,130 kN/m,
# c w ~ 0), so the cheapest force is in phase with the inertia. The model-based Kalman filter
# estimates the wave force (an oscillator at the wave frequency, with the measured line forces as
# input); the controller feeds a fraction g of it forward (predicted 0.1 s ahead: the force loop's
# lag) plus a small D that damps the lines' natural mode (0.22 rad/s). Closed form: X = (1 - g) F0 /
# |k - M w^2 + i kd w| = 0.139 m for g = 0.47 with ~3,900 kN of force, about half of what damping needs.
# Allocation: minimum tension + a biased, smooth front/aft hand-over (Figure 5-36).
description: surge base case, beyond Lee (wave-force feedforward), hydraulic line tension actuators
system: line_tension
axis: surge
duration_s: 300
seed: 1
exchange_rate_hz: 20
excitation: {type: regular, amplitude_kn: 8000, frequency_rad_s: 0.63, ramp_s: 60}
estimator:
  model: wave_force
  wave_force_sigma_kn: 1000
  prediction_horizon_s: 0.1
controller: {kp_kn_m: 0, ki_kn_m_s: 0, kd_kn_s_m: 8000, wave_feedforward_gain: 0.47}
allocator: {min_tension_kn: 100, bias_tension_kn: 100}
actuators: {medium: hydraulic, controller: ff_pi}
