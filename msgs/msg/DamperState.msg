# One damping device of the Clamping system, or a group of identical devices acting as one
# (all devices on one side of the cargo share a clamp valve command and see the same motion).
string device_id
# +1: on the + side of the cargo (pushes it toward -axis); -1: on the - side (pushes toward +axis).
int8 side
# Number of identical devices this state stands for.
uint16 devices
# Absolute chamber pressures [Pa].
float64 p1_pa
float64 p2_pa
# Piston displacement into the cylinder from its installed position [m], and its rate [m/s].
float64 piston_position_m
float64 piston_velocity_m_s
# Force of ONE device's pad on the cargo hull [N], >= 0 (a device only pushes).
float64 contact_force_n
# Outward force of one device's hydraulics + fender + end stops [N] (4-9 plus the fender).
float64 device_force_n
bool contact
# Pressure relief valve opening, 0 (shut) .. 1 (fully open).
float64 relief_opening
# Control-valve diameter applied over the last step [m].
float64 control_valve_diameter_m
