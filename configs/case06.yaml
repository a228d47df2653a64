# Case 6 of the paper's Table I: IMU + DVL + pressure, no camera (dead reckoning; paper's
# Table II: 3.54 m X, 2.87 m Y, 3.21 m XY RMSE over ~200 m on the field data).
include: common.yaml

plugins:
  dvl_velocity:                       # paper §III.C, Eq. 5
    sigma: [0.05, 0.05, 0.05]         # m/s (the simulated unit's horizontal noise)
  pressure:                           # paper §III.D, Eq. 6
    sigma: 0.01                       # m (100 Pa)

output:
  trajectory: case06.tum
  covariance: case06.cov.csv
