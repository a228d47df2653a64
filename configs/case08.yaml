# Case 8 of the paper's Table I: VIO with the sliding window: visual + IMU, no DVL, no pressure,
# no keyframes (the paper's VIO runs failed under hovering; ours stop with exit 1 and the reason
# when the divergence guard of visual_msckf trips, never with NaN in the trajectory).
# Table I row: visual Y, DVL N, IMU Y, pressure N, enhancement N, keyframe N.
# Every plugin's parameters come from configs/plugins/<plugin>.yaml, identical in every case; the
# cases differ only in which plugins they include.
include:
  - common.yaml
  - plugins/visual_msckf.yaml

output:
  trajectory: case08.tum
  covariance: case08.cov.csv
