# Case 1 of the paper's Table I: the paper's method: visual + DVL + pressure with DVL-aided
# enhancement and keyframes (Table II: 0.39 m X, 1.82 m Y, 1.11 m XY).
# Table I row: visual Y, DVL Y, IMU Y, pressure Y, enhancement Y, keyframe Y.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/dvl_velocity.yaml
  - plugins/pressure.yaml
  - plugins/dvl_enhancer.yaml
  - plugins/keyframe.yaml

output:
  trajectory: case01.tum
  covariance: case01.cov.csv
