# calib: calibration targets, intrinsics and extrinsics, rig file formats (OpenCV).
meshsteer_add_library(meshsteer_calib
  SRCS rig_io.cc
  DEPS meshsteer_core
  PRIVATE_DEPS opencv_core)

meshsteer_add_test(calib_rig_io_test SRCS rig_io_test.cc DEPS meshsteer_calib)
