# vision: capture, detection, reconstruction (issue 6).
#   detect/  AprilTag and colour-marker detectors (libapriltag and OpenCV stay private here)
add_subdirectory(detect)
#   capture/ frame sources: video files, image folders (V4L2 devices to come)
add_subdirectory(capture)
#   reconstruct/ triangulation of 3D markers, tracking spec (Ceres and yaml-cpp stay private here)
add_subdirectory(reconstruct)
