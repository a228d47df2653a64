# Case 9 of the paper's Table I: VIO with keyframes and pressure: no DVL (the paper's VIO runs
# failed under hovering).
# Table I row: visual Y, DVL N, IMU Y, pressure Y, enhancement N, keyframe Y.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/pressure.yaml
  - plugins/keyframe.yaml

output:
  trajectory: case09.tum
  covariance: case09.cov.csv
