# vision: capture, detection, reconstruction (issue 6).
#   detect/  AprilTag and colour-marker detectors (libapriltag and OpenCV stay private here)
add_subdirectory(detect)
#   capture/ frame sources: video files, image folders, V4L2 cameras, the MJPEG AVI writer
add_subdirectory(capture)
#   reconstruct/ triangulation of 3D markers, tracking spec (Ceres and yaml-cpp stay private here)
add_subdirectory(reconstruct)
#   overlay/ overlay videos: detections, ids and reprojected 3D markers drawn on camera frames
add_subdirectory(overlay)
#   frontend/ the per-frame marker front end shared by track, run and live: sources -> detection
#   -> identities -> 3D markers
add_subdirectory(frontend)
