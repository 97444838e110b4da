# Ground-truth state of one line tension actuator in the plant.
string actuator_id
# Kind of actuator model: "ideal" (stand-in), "hydraulic" or "pneumatic" (the thesis's cylinders).
string model
# Total tension of the actuator's lines [N].
float64 tension_n
# Valve opening applied over the last step, fraction of full opening [-1, 1].
float64 valve_opening
# Rod retraction into the cylinder from full extension [m] (0 for the ideal stand-in).
float64 stroke_m
# Volumetric flow from supply [m^3/s] and the power supply pressure x flow [W] (0 for the stand-in).
float64 flow_m3_s
float64 power_w
# Energy the supply has delivered to this actuator since the start [J] (0 for the stand-in).
float64 energy_j
# Chamber 2 and supply absolute pressures [Pa] (0 for the stand-in).
float64 chamber_pressure_pa
float64 supply_pressure_pa
