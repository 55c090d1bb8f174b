# vision/overlay: overlay videos of `track --overlay DIR` (issue 6): detections, ids and
# reprojected 3D markers drawn on the camera frames, written as MJPEG AVI through capture's
# AviWriter. OpenCV is private: the public header needs core only.

meshsteer_add_library(meshsteer_overlay
  SRCS overlay.cc
  DEPS meshsteer_core meshsteer_capture
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs)

meshsteer_add_test(overlay_test SRCS overlay_test.cc
                   DEPS meshsteer_overlay opencv_core opencv_videoio)
