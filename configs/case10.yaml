# Case 10 of the paper's Table I: VIO with the sliding window and pressure: visual + IMU +
# pressure, no DVL, no keyframes (the paper's VIO runs failed under hovering).
# Table I row: visual Y, DVL N, IMU Y, pressure Y, enhancement N, keyframe N.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml
  - plugins/pressure.yaml

output:
  trajectory: case10.tum
  covariance: case10.cov.csv
