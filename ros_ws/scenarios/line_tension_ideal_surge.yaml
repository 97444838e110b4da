# The surge base case with Lee's active tension control closing the loop through the whole graph:
# sensors -> Kalman estimator -> PID + tension allocation -> actuator controllers -> valves -> plant.
# The actuators are the IDEALISED STAND-IN (valve opening sets tension rate, 0..4,000 kN each,
# two front pulling +x, two aft pulling -x as in Figure 5-1); the standard lines stay in place.
description: surge base case with active tension control (idealised actuators)
system: line_tension_ideal
axis: surge
duration_s: 300
seed: 1
excitation:
  type: regular
  amplitude_kn: 8000
  frequency_rad_s: 0.63
  ramp_s: 60
summary:
  settle_after_s: 160
