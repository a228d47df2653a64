# DVL-aided feature enhancement (paper §IV, Algorithm 1, Eq. 9-10): cases 1, 3, 5 of Table I.
plugins:
  dvl_enhancer:
    clouds: 4                   # m: clouds nearest in time to the anchor frame
    buffer_seconds: 10.0        # s of DVL clouds kept
    sigma_z: 0.2                # m: clouds with a larger spread of global z are rejected (holes)
    interpolation: inverse_depth
