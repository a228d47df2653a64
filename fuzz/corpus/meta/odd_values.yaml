name: x
rates: { imu: 1e308, dvl: -1 }
extrinsics:
  imu_T_dvl: { q: [0, 0, 0], p: [1, 2, 3] }
camera: { width: 0, height: -5, distortion: [1, 2] }
environment: { gravity: .nan }
extra: { a: [1, 2], b: { c: d } }
