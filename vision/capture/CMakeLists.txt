# vision/capture: frame sources (issue 6). OpenCV stays private: the public headers need core only.

# V4L2 device access through raw ioctls (no OpenCV, no libv4l): links into the small probe.
meshsteer_add_library(meshsteer_v4l2
  SRCS v4l2_device.cc
  DEPS meshsteer_core)

meshsteer_add_library(meshsteer_capture
  SRCS avi_writer.cc camera_sync.cc frame_source.cc v4l2_frame_source.cc
  DEPS meshsteer_core meshsteer_v4l2
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
find_package(Threads REQUIRED)
target_link_libraries(meshsteer_capture PUBLIC Threads::Threads)

# The emulated V4L2 device behind the syscall seam (test tier 1); links OpenCV for MJPEG frames.
meshsteer_add_library(meshsteer_emulated_v4l2
  SRCS emulated_v4l2.cc
  DEPS meshsteer_v4l2
  PRIVATE_DEPS opencv_core opencv_imgcodecs)

# The kernel test tier's probe (run inside qemu against vivid): device library + core only, and
# libstdc++/libgcc linked in, so that its shared-library closure is just libc.
meshsteer_add_executable(meshsteer_v4l2_probe SRCS v4l2_probe.cc DEPS meshsteer_v4l2)
target_link_options(meshsteer_v4l2_probe PRIVATE -static-libstdc++ -static-libgcc)

meshsteer_add_test(capture_frame_source_test SRCS frame_source_test.cc
                   DEPS meshsteer_capture opencv_core opencv_imgcodecs opencv_videoio)
meshsteer_add_test(capture_v4l2_device_test SRCS v4l2_device_test.cc
                   DEPS meshsteer_capture meshsteer_emulated_v4l2 opencv_core opencv_imgcodecs)
meshsteer_add_test(capture_camera_sync_test SRCS camera_sync_test.cc
                   DEPS meshsteer_capture meshsteer_emulated_v4l2)
meshsteer_add_test(capture_avi_writer_test SRCS avi_writer_test.cc
                   DEPS meshsteer_capture meshsteer_emulated_v4l2)

# Kernel tier of the V4L2 tests: qemu + Debian kernel + vivid (after meshsteer_v4l2_probe).
add_subdirectory(vm)
