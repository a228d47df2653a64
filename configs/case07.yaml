# Case 7 of the paper's Table I: VIO with keyframes: visual + IMU, no DVL, no pressure (the paper's
# VIO runs failed under hovering).
# Table I row: visual Y, DVL N, IMU Y, pressure N, enhancement N, keyframe Y.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/keyframe.yaml

output:
  trajectory: case07.tum
  covariance: case07.cov.csv
