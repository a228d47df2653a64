# Case 5 of the paper's Table I: case 1 without pressure (Table II: 1.45 m X, 1.45 m Y, 1.45 m XY).
# Table I row: visual Y, DVL Y, IMU Y, pressure N, enhancement Y, keyframe Y.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/dvl_velocity.yaml
  - plugins/dvl_enhancer.yaml
  - plugins/keyframe.yaml

output:
  trajectory: case05.tum
  covariance: case05.cov.csv
