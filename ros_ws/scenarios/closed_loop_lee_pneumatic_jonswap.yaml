# JONSWAP variant (irregular sea, Hs 2 m, Tp 10 s, gamma 3.3; the force scaled as in docs/scenarios.md, "JONSWAP force": the design force corresponds to the standard system's most probable 3-hour maximum).
# The surge base case (8,000 kN at 0.63 rad/s) through the complete system with Lee's active
# tension control: sensors -> Kalman estimator -> PID + tension allocation -> four physical
# pneumatic (nitrogen) line tension actuators (Figure 5-1: front 2 x 58 m, aft 2 x 35 m lines) -> valves -> plant.
# Lee's PID is the reference (issue 8): D on the estimated velocity does the work (pure damping
# needs ~6,600 kN for 0.15 m, SPEC 5); a small P holds the drift (a positive P adds stiffness, which
# at 0.63 rad/s makes the motion worse: kept small). The velocity comes from the model-based
# (wave_force) filter: on the constant-acceleration filter the same PID misses 0.15 m (its velocity
# noise x Kd is ~500 kN of demand noise the 0.5 s valves cannot follow; docs/results).
description: surge base case, Lee's PID, pneumatic (nitrogen) line tension actuators, JONSWAP Hs 2 m Tp 10 s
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
controller: {kp_kn_m: 1000, ki_kn_m_s: 20, kd_kn_s_m: 85000}
# 200 kN minimum per actuator: the force loop undershoots by up to ~150 kN where the demand drops fastest
allocator: {min_tension_kn: 200, bias_tension_kn: 400}
actuators: {medium: pneumatic, controller: ff_pi}
