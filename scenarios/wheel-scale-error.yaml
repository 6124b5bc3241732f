# Wet soil: the wheels slip 5 % (odometry reads 5 % more than the ground gives), DGPS. Dead
# reckoning drifts; the filter learns the scale and never locks the GPS out: no inconsistency,
# no hold, no operator.
gps: {model: dgps, rate_hz: 5}
wheels: {slip: 0.05}
