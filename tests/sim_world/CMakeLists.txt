# The under-ice world (IceSurface) and the simulated camera (CameraSimulator): issue 3, item 1/3.
dvio_add_test(test_sim_world
  SOURCES test_ice_surface.cpp test_camera_sim.cpp
  LIBRARIES dvio_sim)
