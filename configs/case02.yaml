# Case 2 of the paper's Table I: case 1 without the DVL-aided enhancement (Table II: 0.42 m X, 1.86
# m Y, 1.14 m XY).
# Table I row: visual Y, DVL Y, IMU Y, pressure Y, enhancement N, keyframe Y.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/dvl_velocity.yaml
  - plugins/pressure.yaml
  - plugins/keyframe.yaml

output:
  trajectory: case02.tum
  covariance: case02.cov.csv
