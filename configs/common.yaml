# Shared by every case (configs/caseNN.yaml: `include: common.yaml`, then its own sensors under
# `plugins:`).  Keys and their meaning: docs/config.md.  A case overrides any key it repeats.

# The embedded default: the synthetic under-ice scenario (PRODUCT.md §6), generated in process.
dataset: synthetic:icewater?seed=1

# IMU noise densities: the dataset's own (meta.yaml `noise:`; the simulated data carry the paper's
# GLRC figures, ../shared/spec/NOTES.md).  A config that must override them sets `imu:` (e.g. `--set
# imu.gyro_noise=2e-4` in a sweep); the run summary prints each figure and where it came from.

# Initialization (issue 4): static window when the vehicle starts at rest, DVL-aided alignment
# from a moving start; the method used and its time are logged.
init:
  type: dvl_imu_init
  mode: auto
  static_window: 2.0      # s
  dvl_window: 20.0        # s
  sigma_roll_pitch: 0.005 # rad
  sigma_yaw: 0.001        # rad (yaw is 0 by definition of G)
  sigma_v: 0.05           # m/s
  # sigma_bg and sigma_ba (the initial bias sigmas) come from the IMU's turn-on bias, imu.gyro_bias /
  # imu.accel_bias or meta.yaml noise.gyro_bias / accel_bias, else 5e-4 rad/s and 0.02 m/s^2.

filter:
  chi2_percentile: 0.95
  chi2_multiplier: 1.0

output:
  rate: 10                # Hz, pose rate of the trajectory when no camera plugin runs
