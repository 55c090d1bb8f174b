# core: the types passed between stages, their geometry, the error policy (Eigen only).
meshsteer_add_library(meshsteer_core
  SRCS
    atomic_file.cc
    camera.cc
    error.cc
    image_view.cc
    marker_trajectories.cc
  DEPS Eigen3::Eigen)

meshsteer_add_test(core_camera_test SRCS camera_test.cc DEPS meshsteer_core)
meshsteer_add_test(core_marker_trajectories_test SRCS marker_trajectories_test.cc
                   DEPS meshsteer_core)
meshsteer_add_test(core_atomic_file_test SRCS atomic_file_test.cc DEPS meshsteer_core)

add_subdirectory(formats)
