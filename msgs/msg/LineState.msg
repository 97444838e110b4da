# One line (or a group of parallel lines acting as one) between HTV and cargo.
string name
# Sign of the force the line puts on the cargo along the axis: +1 pulls toward +x/+y, -1 toward -x/-y.
int8 direction
# Tension [N], never negative (a Dyneema line cannot push).
float64 tension_n
# Axial stiffness of the line group [N/m].
float64 stiffness_n_per_m
# True while the line carries no tension.
bool slack
