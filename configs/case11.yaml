# Case 11 (not in the paper's Table I): case 8 (VIO with the sliding window: visual + IMU) plus
# zero-velocity updates while the vehicle stands still (plugins/zero_velocity).  What it does to
# the VIO's failure under hovering: docs/results.md.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/zero_velocity.yaml

output:
  trajectory: case11.tum
  covariance: case11.cov.csv
