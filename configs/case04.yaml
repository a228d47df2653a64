# Case 4 of the paper's Table I: visual + DVL + pressure, neither enhancement nor keyframes (Table
# II: 1.23 m X, 2.29 m Y, 1.76 m XY).
# Table I row: visual Y, DVL Y, IMU Y, pressure Y, enhancement N, keyframe N.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/dvl_velocity.yaml
  - plugins/pressure.yaml

output:
  trajectory: case04.tum
  covariance: case04.cov.csv
