# vision/detect: AprilTag (libapriltag + own sub-pixel edge refinement) and colour-marker
# detectors (issue 6). libapriltag and OpenCV are private: public headers need Eigen and core only.

meshsteer_add_library(meshsteer_detect
  SRCS
    apriltag_detector.cc
    colour_marker_detector.cc
    edge_refine.cc
  DEPS meshsteer_core
  PRIVATE_DEPS apriltag::apriltag opencv_core opencv_imgproc)

# The accuracy tests render ground-truth scenes with samples/render (a test-only dependency:
# the library itself never links the synthetic world).
meshsteer_add_test(detect_apriltag_detector_test SRCS apriltag_detector_test.cc
                   DEPS meshsteer_detect meshsteer_render opencv_core opencv_imgcodecs
                        opencv_imgproc apriltag::apriltag-utils)
meshsteer_add_test(detect_colour_marker_detector_test SRCS colour_marker_detector_test.cc
                   DEPS meshsteer_detect meshsteer_render)
meshsteer_add_benchmark(detect_benchmark SRCS detect_benchmark.cc
                        DEPS meshsteer_detect meshsteer_render)
