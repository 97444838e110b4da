# The surge base case with Lee's active tension control closing the loop through the whole graph:
# sensors -> Kalman estimator -> PID + tension allocation -> actuator controllers -> valves -> plant.
# The actuators are the IDEALISED STAND-IN (valve opening sets tension rate, 0..4,000 kN each,
# two front pulling +x, two aft pulling -x as in Figure 5-1); the standard lines stay in place.
description: surge base case with active tension control (idealised actuators)
system: line_tension_ideal
axis: surge
duration_s: 300
seed: 1
# 20 Hz exchange instead of the 50 Hz default: 200 samples per wave period; the valve spool lag
# (0.05 s) is integrated exactly inside the valve node and the force loop (time constant 0.2 s)
# has Kp * R * dt = 0.25 per step. Same motion as at 50 Hz within 3 mm (in-process check), and
# the 13-process graph runs 2.5 times faster.
exchange_rate_hz: 20
excitation:
  type: regular
  amplitude_kn: 8000
  frequency_rad_s: 0.63
  ramp_s: 60
summary:
  settle_after_s: 160
