# Case 6 of the paper's Table I: IMU + DVL + pressure, no camera (dead reckoning; paper's
# Table II: 3.54 m X, 2.87 m Y, 3.21 m XY RMSE over ~200 m on the field data).
include: common.yaml

# The sensors' noise figures are the recording's own (meta.yaml noise.dvl_velocity_sigma and
# pressure_sigma; the simulator writes its units' figures there): a case sets them only to override.
plugins:
  dvl_velocity: {}                    # paper §III.C, Eq. 5
  pressure: {}                        # paper §III.D, Eq. 6

output:
  trajectory: case06.tum
  covariance: case06.cov.csv
