# calib: calibration targets, board detection, intrinsics and extrinsics, rig file formats.
# OpenCV (calib3d, aruco), libapriltag and Ceres stay private.

meshsteer_add_library(meshsteer_calib
  SRCS
    anipose_io.cc
    board.cc
    board_detect.cc
    board_print.cc
    calibrate.cc
    calibrate_videos.cc
    calibration_report.cc
    opencv_baseline.cc
    rig_io.cc
  DEPS meshsteer_core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio opencv_calib3d
               opencv_aruco apriltag::apriltag Ceres::ceres)

meshsteer_add_test(calib_rig_io_test SRCS rig_io_test.cc DEPS meshsteer_calib)
meshsteer_add_test(calib_board_test SRCS board_test.cc DEPS meshsteer_calib)
# Label "slow": about 2 min in Release and over 10 min under ASan (bundle adjustments on
# thousands of synthetic views); the sanitizer run skips it (`.ci/setup sanitize`).
meshsteer_add_test(calib_calibrate_test SRCS calibrate_test.cc
                   DEPS meshsteer_calib opencv_core opencv_calib3d LABELS slow)

# Accuracy tables for docs/calibration.md (synthetic presets, OpenCV's stereo sample, rendered
# scenes), each against the OpenCV baseline: calib_bench synthetic | real DIR | rendered DIR.
meshsteer_add_executable(calib_bench SRCS calib_bench.cc
                         DEPS meshsteer_calib meshsteer_scene meshsteer_render meshsteer_core)
