# Zero-velocity updates while the vehicle stands still (issue 13; after OpenVINS's zero-velocity
# updater): standstill from the rotation-compensated feature disparity when a camera tracks enough
# features, else from the IMU standstill test (dvio/standstill.hpp); velocity and IMU-measurement
# updates through the chi-square gate.  Keys: `dvio plugins --describe zero_velocity`.
plugins:
  zero_velocity:
    sigma_v: 0.01               # m/s, velocity jitter of a still platform
    max_disparity: 0.5          # px beyond the pixel noise that still counts as still
