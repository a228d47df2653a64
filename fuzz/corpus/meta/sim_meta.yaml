# dvio dataset description (docs/dataset.md).  SI units; angles in files are radians
# except where a key ends in _deg.  A_T_B is the pose of frame B in frame A:
# q = R_BtoA as a Hamilton quaternion [x, y, z, w], p = B's origin in A (m).
name: "icewater"
rates:  # Hz
  imu: 100
  dvl: 4
  pressure: 2
  camera: 15
extrinsics:
  imu_T_dvl: {p: [0.15, 0, 0.2], q: [0, 0, 0.38268343236508984, 0.9238795325112867]}
  imu_T_cam: {p: [0.2, 0, 0.1], q: [0, 0, -0.7071067811865475, 0.7071067811865476]}
  dvl_T_pressure: {p: [0, 0.05, -0.05], q: [0, 0, 0, 1]}
camera:  # pinhole, radial-tangential distortion [k1, k2, p1, p2]
  width: 808
  height: 620
  fx: 420
  fy: 420
  cx: 403.5
  cy: 309.5
  distortion: [-0.05, 0.01, 0.0005, -0.0003]
dvl:
  beam_angle_deg: 25
  beam_dirs:  # unit vectors in the DVL frame
    - [0.29883623873011983, 0.29883623873011983, 0.9063077870366499]
    - [-0.29883623873011983, 0.29883623873011983, 0.9063077870366499]
    - [-0.2988362387301199, -0.29883623873011983, 0.9063077870366499]
    - [0.2988362387301198, -0.2988362387301199, 0.9063077870366499]
environment:
  water_density: 1000  # kg/m^3
  gravity: 9.80733  # m/s^2
  atmosphere_pa: 101325
noise:
  gyro_noise: 8e-05  # rad/s/sqrt(Hz)
  accel_noise: 0.00042  # m/s^2/sqrt(Hz)
  gyro_walk: 5.3e-06  # rad/s^2/sqrt(Hz)
  accel_walk: 2.9e-05  # m/s^3/sqrt(Hz)
  dvl_velocity_sigma: 0.05  # m/s per axis
  dvl_range_sigma: 0.02  # m
  pressure_sigma: 100  # Pa
  pixel_sigma: 1  # px
time_offsets:  # t_IMU = t_sensor + t_d (s)
  dvl: 0
  camera: 0
  pressure: 0
extra:
  "sim.accel_bias0": "-0.008138172221835478 0.012704721999741344 0.005184279646352456"
  "sim.camera_mode": "none"
  "sim.depth_at_start": "4"
  "sim.duration": "90"
  "sim.dvl_beam_sigma": "0.029883623873011987"
  "sim.dvl_scale": "1"
  "sim.gyro_bias0": "-0.0004674934392430247 -1.512306654542495e-05 0.0008717168364485523"
  "sim.ice_mean_z": "3.73"
  "sim.noise": "true"
  "sim.scenario": "icewater"
  "sim.seed": "1"
  "sim.trajectory": "plan"
  "sim.water_level_z": "4"
