# apps: the meshsteer program. main.cc parses the command line; each command is a function.
meshsteer_add_library(meshsteer_commands
  SRCS
    board.cc
    calibrate.cc
    cameras.cc
    record.cc
    animate.cc
    command_util.cc
    convert.cc
    demo.cc
    detect.cc
    eval.cc
    file_kind.cc
    info.cc
    live.cc
    live_page.cc
    live_view.cc
    markers_from_mesh.cc
    mesh_pictures.cc
    progress_bar.cc
    run.cc
    synth.cc
    track.cc
    train.cc
  DEPS meshsteer_marker_formats meshsteer_mesh_io meshsteer_evaluation meshsteer_calib
       meshsteer_sample_data meshsteer_scene meshsteer_transfer meshsteer_transfer_heldout
       meshsteer_render meshsteer_capture meshsteer_detect meshsteer_reconstruct meshsteer_frontend meshsteer_overlay opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)

# The live view's web server (cpp-httplib, Debian's libcpp-httplib-dev) and where three.js is
# looked for by default (.ci/setup installs npm's three package there).
target_link_libraries(meshsteer_commands PRIVATE PkgConfig::HTTPLIB)
set(MESHSTEER_WEB_DIR "$ENV{HOME}/.cache/meshsteer-web" CACHE PATH
    "npm folder of the live view's web packages (three, playwright-core for its test)")
set(MESHSTEER_THREE_DIR "${MESHSTEER_WEB_DIR}/node_modules/three/build" CACHE PATH
    "three.js build folder served by meshsteer live")
target_compile_definitions(meshsteer_commands PRIVATE
                           MESHSTEER_DEFAULT_THREE_DIR="${MESHSTEER_THREE_DIR}")

meshsteer_add_executable(meshsteer SRCS main.cc DEPS meshsteer_commands CLI11::CLI11)

meshsteer_add_test(apps_commands_test SRCS commands_test.cc DEPS meshsteer_commands)
if(TARGET apps_commands_test)
  target_compile_definitions(apps_commands_test PRIVATE MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>")
  add_dependencies(apps_commands_test meshsteer)
  # The whole demo and the rendered-video detection take minutes under the sanitizers: a
  # second entry labelled slow runs them (the sanitizer run skips it; the normal suite runs all).
  set_tests_properties(apps_commands_test PROPERTIES
                       ENVIRONMENT "GTEST_FILTER=-Meshsteer.DemoWritesEveryFormatAndInfoReadsThem:Meshsteer.DetectFindsRenderedTagsAtTheirTrueCentres")
  add_test(NAME apps_commands_pipeline_test COMMAND apps_commands_test
           --gtest_filter=Meshsteer.DemoWritesEveryFormatAndInfoReadsThem:Meshsteer.DetectFindsRenderedTagsAtTheirTrueCentres)
  set_tests_properties(apps_commands_pipeline_test PROPERTIES LABELS "slow" TIMEOUT 600)
endif()

# Calibration commands (issue 5): calibrate and board on small synthetic scenes (seconds).
# Labelled ceres-covariance: under ASan, ceres::Covariance (Debian's static libceres.a, built
# without the sanitizer) frees a matrix that an instrumented Eigen instantiation allocated with
# Eigen's hand-made aligned malloc ("bad-free" inside CovarianceImpl); the sanitizer run skips
# it, the normal suite runs it.
meshsteer_add_test(apps_calibrate_commands_test SRCS calibrate_commands_test.cc
                   DEPS meshsteer_commands meshsteer_scene meshsteer_calib opencv_core
                        opencv_imgcodecs opencv_videoio
                   LABELS ceres-covariance)
if(TARGET apps_calibrate_commands_test)
  target_compile_definitions(apps_calibrate_commands_test PRIVATE
                             MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>"
                             MESHSTEER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(apps_calibrate_commands_test meshsteer)
endif()

# Blender import of the outputs (skips where blender is not installed).
meshsteer_add_test(apps_blender_import_test SRCS blender_import_test.cc)
if(TARGET apps_blender_import_test)
  target_compile_definitions(apps_blender_import_test PRIVATE
    MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>"
    MESHSTEER_BLENDER_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/testdata/blender_import_check.py")
  add_dependencies(apps_blender_import_test meshsteer)
endif()

# Track command (issue 6): synth renders two 3-camera scenes of 3 frames (about 15 s), track runs.
meshsteer_add_test(apps_track_commands_test SRCS track_commands_test.cc
                   DEPS meshsteer_marker_formats meshsteer_calib opencv_core opencv_videoio
                        opencv_imgcodecs nlohmann_json::nlohmann_json)
if(TARGET apps_track_commands_test)
  target_compile_definitions(apps_track_commands_test PRIVATE
                             MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>")
  add_dependencies(apps_track_commands_test meshsteer)
endif()

# Run command (issue 7), end to end from rendered videos to mesh against the ground truth:
# synth renders a board and a colour-marker trot for 3 cameras, train, run (about a minute).
meshsteer_add_test(apps_run_commands_test SRCS run_commands_test.cc LABELS slow)
if(TARGET apps_run_commands_test)
  target_compile_definitions(apps_run_commands_test PRIVATE
                             MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>")
  add_dependencies(apps_run_commands_test meshsteer)
endif()

# Capture commands (issue 6): cameras and record against the emulated V4L2 device, including an
# unplug mid-recording and SIGTERM/SIGKILL of a recording child process (a few seconds).
meshsteer_add_test(apps_capture_commands_test SRCS capture_commands_test.cc
                   DEPS meshsteer_commands meshsteer_capture meshsteer_emulated_v4l2)
if(TARGET apps_capture_commands_test)
  target_compile_definitions(apps_capture_commands_test PRIVATE MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>")
  add_dependencies(apps_capture_commands_test meshsteer)
endif()

# demo --two-performers (issue 7, paper's Figure 1): two synthetic people steer the horse (about
# 17 s; labelled slow because synth, train and animate take minutes under the sanitizers).
meshsteer_add_test(apps_two_performers_demo_test SRCS two_performers_demo_test.cc
                   DEPS meshsteer_transfer meshsteer_mesh_io LABELS slow)
if(TARGET apps_two_performers_demo_test)
  target_compile_definitions(apps_two_performers_demo_test PRIVATE
                             MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>")
  add_dependencies(apps_two_performers_demo_test meshsteer)
endif()

# meshsteer live (issue 7): markers as track tracks them, a mesh per frame, the web view in
# headless Chromium (playwright-core from MESHSTEER_WEB_DIR, installed by .ci/setup), mistakes.
meshsteer_add_test(apps_live_commands_test SRCS live_commands_test.cc
                   DEPS meshsteer_marker_formats opencv_core opencv_imgcodecs LABELS slow)
if(TARGET apps_live_commands_test)
  target_compile_definitions(apps_live_commands_test PRIVATE
                             MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>"
                             MESHSTEER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             MESHSTEER_WEB_DIR="${MESHSTEER_WEB_DIR}")
  add_dependencies(apps_live_commands_test meshsteer)
  set_tests_properties(apps_live_commands_test PROPERTIES TIMEOUT 900)
endif()
