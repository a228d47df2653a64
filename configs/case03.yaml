# Case 3 of the paper's Table I: case 1 without keyframes: the sliding window (Table II: 1.34 m X,
# 2.09 m Y, 1.71 m XY).
# Table I row: visual Y, DVL Y, IMU Y, pressure Y, enhancement Y, keyframe N.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/dvl_velocity.yaml
  - plugins/pressure.yaml
  - plugins/dvl_enhancer.yaml

output:
  trajectory: case03.tum
  covariance: case03.cov.csv
