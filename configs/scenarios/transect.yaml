# transect: a hover-free variant of icewater (same world, sensors and noise) for checking visual-
# inertial odometry without DVL (issue 5): the vehicle starts at cruise depth, 1.7 m under the ice,
# rests 3 s for the static initialization and drives one 40 m transect.  There is no hover, rise or
# turn on the spot, the manoeuvres without parallax under which VIO fails (paper Sec. V).
name: transect
seed: 1            # run seed: every sensor noise stream derives from it (the world does not)
duration: 0        # s; 0 = the whole plan (108 s)
noise: true        # false: all sensor noise, biases and random walks are zero

environment:
  depth_at_start: 2.0      # m, depth of the G origin (the IMU at t = 0); water surface at z = 2
  water_density: 1000.0    # kg/m^3, fresh water
  gravity: 9.80733         # m/s^2 (paper's field configuration)
  atmosphere: 101325.0     # Pa

ice:
  draft: 0.27                  # m, mean underside below the water surface (30 cm ice floats 3 cm high)
  undulation_amplitude: 0.25   # m, smooth undulation (peak)
  undulation_wavelength: 12.0  # m
  roughness_amplitude: 0.03    # m, small-scale roughness (peak)
  roughness_wavelength: 0.6    # m
  seed: 7                      # world seed (fixed: the site is the same for every run seed)
  texel: 0.004                 # m per texture texel
  texture_size: 2048           # texels per texture tile side (power of two)
  bubble_density: 80.0         # air bubbles per m^2
  crack_density: 0.3           # cracks per m^2
  brightness_variation: 0.3    # relative peak of the metre-scale brightness variation
  hole_albedo: 0.03            # dark water seen in a hole
  holes:
    - { x: 0.0, y: 0.0, size: [1.0, 1.0] }   # deployment hole, above the start
    - { x: 10.0, y: 0.0, diameter: 0.2 }     # drilled holes every 10 m ...
    - { x: 16.0, y: 0.0, diameter: 0.2 }     # ... except the second one (paper §V)
    - { x: 20.0, y: 0.0, diameter: 0.2 }
    - { x: 30.0, y: 0.0, diameter: 0.2 }
    - { x: 40.0, y: 0.0, diameter: 0.2 }

trajectory:
  speed: 0.4            # m/s, cruise speed along a transect
  accel_time: 5.0       # s, to reach cruise speed and to stop again
  vertical_speed: 0.1   # m/s, peak rate of a rise
  turn_rate_deg: 8.0    # deg/s, peak yaw rate of a turn (turns are made on the spot)
  motion_fade_in: 10.0  # s, the small motions below grow from zero so the start is at rest
  rest_at_start: 5.0    # s of exact rest before they start: the static initialization's window
  roll:  { amplitude_deg: 2.0, period: 7.3, phase_deg: 0.0 }
  pitch: { amplitude_deg: 1.5, period: 9.7, phase_deg: 40.0 }
  yaw:   { amplitude_deg: 1.0, period: 23.0, phase_deg: 0.0 }   # heading wobble
  sway:  { amplitude: 0.10, period: 40.0, phase_deg: 0.0 }      # m, across the transects (G y)
  heave: { amplitude: 0.02, period: 17.0, phase_deg: 0.0 }      # m
  plan:   # maneuvers in order; each starts and ends at rest (see icewater.yaml)
    - hover: 3           # at rest for the static initialization
    - transect: 40       # out along +x, 1.7 m under the ice

pose_file:              # used by `dvio sim --trajectory FILE.tum` (or --set pose_file.path=FILE)
  knot_spacing: 0.1     # s between the B-spline's control poses (larger: smoother)
  ice_clearance: 1.5    # m, mean ice underside above the path's mean height

imu:                    # paper's field configuration (GLRC unit)
  rate: 100.0           # Hz
  gyro_noise: 8.0e-5    # rad/s/sqrt(Hz)
  accel_noise: 4.2e-4   # m/s^2/sqrt(Hz)
  gyro_walk: 5.3e-6     # rad/s^2/sqrt(Hz)
  accel_walk: 2.9e-5    # m/s^3/sqrt(Hz)
  gyro_bias_sigma: 5.0e-4   # rad/s, SD of each axis of the random initial gyro bias
  accel_bias_sigma: 1.0e-2  # m/s^2, SD of each axis of the random initial accel bias

dvl:                    # upward-looking, 4 Janus beams
  rate: 4.0             # Hz
  beam_angle_deg: 25.0  # off the DVL +z boresight
  beam_azimuth_deg: 45.0  # beam 1 azimuth about DVL +z from +x; the others follow 90 deg apart
  velocity_sigma: 0.05  # m/s, SD of the horizontal axes of the solved velocity (per-beam noise follows)
  range_sigma: 0.02     # m, per beam
  min_range: 0.2        # m
  max_range: 30.0       # m
  scale: 1.0            # scale factor on the measured velocity (the paper's unit read ~0.945)
  time_offset: 0.0      # s, t_d with t_IMU = t_DVL + t_d (the field data had ~10 s uncorrected)
  imu_T_dvl: { p: [0.15, 0.0, 0.20], rpy_deg: [0.0, 0.0, 45.0] }

pressure:               # on the DVL housing
  rate: 2.0             # Hz
  sigma: 100.0          # Pa (about 1 cm of water)
  time_offset: 0.0      # s
  dvl_T_pressure: { p: [0.0, 0.05, -0.05], rpy_deg: [0.0, 0.0, 0.0] }

camera:                 # upward monocular camera
  mode: features        # features | render | none
  rate: 15.0            # Hz
  time_offset: 0.0      # s
  intrinsics:           # the paper's 1616x1240 camera downsampled by 0.5
    width: 808
    height: 620
    fx: 420.0
    fy: 420.0
    cx: 403.5
    cy: 309.5
    distortion: [-0.05, 0.01, 0.0005, -0.0003]   # k1, k2, p1, p2
  imu_T_cam: { p: [0.20, 0.0, 0.10], rpy_deg: [0.0, 0.0, -90.0] }   # optical axis up, image x to starboard
  pixel_noise: 1.0      # px, features mode
  image_noise: 2.0      # grey levels, render mode
  falloff: 0.35         # lamp and vignetting fall-off
  gain: 215.0           # grey level of albedo 1 on the axis at reference_range
  ambient: 6.0          # grey level where nothing is lit
  reference_range: 1.5  # m
  exposure: 0.02        # s, for motion blur
  blur_samples: 0       # sub-poses of motion blur (0: off)
  landmark_density: 6.0 # landmarks per m^2 of ice, features mode
  landmark_margin: 6.0  # m: landmarks cover the trajectory's x/y extent plus this margin
  max_range: 8.0        # m
  world_seed: 3         # landmarks (fixed across run seeds)

groundtruth:
  rate: 100.0           # Hz (IMU pose in G, groundtruth.tum)

dropouts:               # [start, end] windows in the sensor's clock (s) with no readings
  imu: []
  dvl: []
  pressure: []
  camera: []
