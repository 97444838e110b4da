# Relative horizontal position of the cargo keel point over its deck target, as a sensor gives it.
# header.stamp is the sim time the sample belongs to.
# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
# False on a dropout or between samples of a sensor slower than the exchange rate:
# then x_m / y_m carry no information and the estimator only predicts.
bool valid
# Relative surge [m] and relative sway [m].
float64 x_m
float64 y_m
# Standard deviation of the measurement noise [m] the sensor claims.
float64 sigma_m
