# vision/frontend: the per-frame marker front end shared by track, run and live (issue 6):
# detection per camera (AprilTag full frame or tracking windows, colour blobs), then 3D markers.
meshsteer_add_library(meshsteer_frontend
  SRCS marker_frontend.cc
  DEPS meshsteer_core meshsteer_reconstruct
  PRIVATE_DEPS meshsteer_detect)
find_package(Threads REQUIRED)
target_link_libraries(meshsteer_frontend PRIVATE Threads::Threads)

# Ground truth: a short rendered scene of the synthetic world (a test-only dependency).
meshsteer_add_test(frontend_marker_frontend_test SRCS marker_frontend_test.cc
                   DEPS meshsteer_frontend meshsteer_scene meshsteer_capture meshsteer_calib
                        meshsteer_marker_formats)
