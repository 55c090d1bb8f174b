# samples/render: software renderer of synthetic webcam images with exact 2D ground truth
# (issue 3). OpenCV (aruco boards, JPEG, AVI) and libapriltag (tag codes) stay private.

meshsteer_add_library(meshsteer_render
  SRCS
    boards.cc
    effects.cc
    patterns.cc
    renderer.cc
    writers.cc
  DEPS meshsteer_core
  PRIVATE_DEPS apriltag::apriltag opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
               opencv_aruco)

meshsteer_add_test(render_renderer_test SRCS renderer_test.cc
                   DEPS meshsteer_render apriltag::apriltag opencv_core opencv_imgproc
                        opencv_calib3d opencv_aruco)
meshsteer_add_test(render_effects_test SRCS effects_test.cc
                   DEPS meshsteer_render opencv_core opencv_imgproc opencv_videoio)
meshsteer_add_benchmark(render_benchmark SRCS render_benchmark.cc DEPS meshsteer_render)
