# vision: capture, detection, reconstruction (issue 6).
#   detect/  AprilTag and colour-marker detectors (libapriltag and OpenCV stay private here)
add_subdirectory(detect)
