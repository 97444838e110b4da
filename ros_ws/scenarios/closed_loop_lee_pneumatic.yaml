# The surge base case (8,000 kN at 0.63 rad/s) through the complete system with Lee's active
# tension control: sensors -> Kalman estimator -> PID + tension allocation -> four physical
# pneumatic (nitrogen) line tension actuators (Figure 5-1: front 2 x 58 m, aft 2 x 35 m lines) -> valves -> plant.
# Lee's PID is the reference (issue 8): D on the estimated velocity does the work (pure damping
# needs ~6,600 kN for 0.15 m, SPEC 5); a small P holds the drift (a positive P adds stiffness, which
# at 0.63 rad/s makes the motion worse: kept small). The velocity comes from the model-based
# (wave_force) filter: on the constant-acceleration filter the same PID misses 0.15 m (its velocity
# noise x Kd is ~500 kN of demand noise the 0.5 s valves cannot follow; docs/results).
description: surge base case, Lee's PID, pneumatic (nitrogen) line tension actuators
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
controller: {kp_kn_m: 1000, ki_kn_m_s: 20, kd_kn_s_m: 85000}
# 200 kN minimum per actuator: the force loop undershoots by up to ~150 kN where the demand drops fastest
allocator: {min_tension_kn: 200, bias_tension_kn: 400}
actuators: {medium: pneumatic, controller: ff_pi}
