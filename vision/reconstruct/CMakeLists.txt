# vision/reconstruct: triangulation of 3D markers from calibrated views, and the tracking spec
# (issue 6). Ceres and yaml-cpp stay private: public headers need Eigen and core only.
meshsteer_add_library(meshsteer_reconstruct
  SRCS
    colour_tracker.cc
    marker_filter.cc
    sequence_adjustment.cc
    tag_centre.cc
    tracking_spec.cc
    triangulate.cc
  DEPS meshsteer_core
  PRIVATE_DEPS Ceres::ceres yaml-cpp)

# The OpenCV baseline (cv::triangulatePoints) is a test-only dependency.
meshsteer_add_test(reconstruct_triangulate_test SRCS triangulate_test.cc
                   DEPS meshsteer_reconstruct opencv_core opencv_calib3d)

meshsteer_add_test(reconstruct_colour_tracker_test SRCS colour_tracker_test.cc
                   DEPS meshsteer_reconstruct)

# Temporal filters (live One Euro, offline zero-phase smoother) on synthetic trajectories.
meshsteer_add_test(reconstruct_marker_filter_test SRCS marker_filter_test.cc
                   DEPS meshsteer_reconstruct)

# Sequence bundle adjustment (extrinsics and time offsets from marker data) on synthetic rigs.
meshsteer_add_test(reconstruct_sequence_adjustment_test SRCS sequence_adjustment_test.cc
                   DEPS meshsteer_reconstruct)
