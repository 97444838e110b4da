# JONSWAP variant (irregular sea, Hs 2 m, Tp 10 s, gamma 3.3; the force scaled as in docs/scenarios.md, "JONSWAP force": the design force corresponds to the standard system's most probable 3-hour maximum).
# The surge base case (8,000 kN at 0.63 rad/s) through the complete system with the controller
# beyond Lee (issue 8): at 0.63 rad/s the surge response is mass-dominated (|k - M w^2| = 30,130 kN/m,
# c w ~ 0), so the cheapest force is in phase with the inertia. The model-based Kalman filter
# estimates the wave force (an oscillator at the wave frequency, with the measured line forces as
# input); the controller feeds a fraction g of it forward (predicted 0.1 s ahead: the force loop's
# lag) plus a small D that damps the lines' natural mode (0.22 rad/s). Closed form: X = (1 - g) F0 /
# |k - M w^2 + i kd w| = 0.139 m for g = 0.47 with ~3,900 kN of force, about half of what damping needs.
# Allocation: minimum tension + a biased, smooth front/aft hand-over (Figure 5-36).
description: surge base case, beyond Lee (wave-force feedforward), hydraulic line tension actuators, JONSWAP Hs 2 m Tp 10 s
system: line_tension
axis: surge
duration_s: 600
seed: 1
exchange_rate_hz: 20
excitation: {type: jonswap, amplitude_kn: 8000, hs_m: 2.0, tp_s: 10.0, gamma: 3.3, ramp_s: 60}
estimator:
  model: wave_force
  # an irregular sea: a broader oscillator (zeta 0.2) whose stationary std is the JONSWAP force's (4,509 kN/m x Hs/4)
  wave_force_sigma_kn: 2250
  wave_damping_ratio: 0.2
  prediction_horizon_s: 0.1
controller: {kp_kn_m: 0, ki_kn_m_s: 0, kd_kn_s_m: 8000, wave_feedforward_gain: 0.47}
allocator: {min_tension_kn: 100, bias_tension_kn: 100}
actuators: {medium: hydraulic, controller: ff_pi}
