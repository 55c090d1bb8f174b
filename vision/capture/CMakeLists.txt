# vision/capture: frame sources (issue 6). OpenCV stays private: the public header needs core only.
meshsteer_add_library(meshsteer_capture
  SRCS frame_source.cc
  DEPS meshsteer_core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)

meshsteer_add_test(capture_frame_source_test SRCS frame_source_test.cc
                   DEPS meshsteer_capture opencv_core opencv_imgcodecs opencv_videoio)
