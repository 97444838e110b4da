# The Kalman estimate of the relative motion along the controlled axis (control_nodes estimator),
# everything a motion controller needs, with the filter's health. header.stamp is the sim time
# of the measurement step it belongs to.
# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
# "surge" or "sway"; the process model: "constant_acceleration" or "wave_force".
string axis
string model
float64 position_m
float64 velocity_m_s
float64 acceleration_m_s2
# wave_force model: the estimated wave force on the cargo [N], the same predicted
# prediction_horizon_s ahead, and the slowly varying rest (current, wind, drift) [N]; 0 otherwise.
float64 wave_force_n
float64 wave_force_predicted_n
float64 prediction_horizon_s
float64 bias_force_n
# Covariance of the state (row-major, state_names order, SI).
string[] state_names
float64[] covariance
# This step's position sample: used, rejected by the innovation gate (an outlier), or none
# (dropout / between samples: nis and innovation_m are NaN).
bool measurement_used
bool measurement_rejected
float64 innovation_m
# Normalised innovation squared y^2 / S (chi-square, 1 degree of freedom, when the filter is consistent).
float64 nis
# Samples rejected by the gate since the start.
uint32 rejected_count
