# samples/scene: scene assembly and the `meshsteer synth` presets (issue 3): creature + gait +
# markers or a calibration board, a webcam rig, rendered videos and exact ground truth, written
# as a scene folder with fixed names (scene_writer.h).
meshsteer_add_library(meshsteer_scene
  SRCS
    scene_options.cc
    scene_scoring.cc
    scene_world.cc
    scene_writer.cc
  DEPS meshsteer_creatures meshsteer_render meshsteer_calib meshsteer_marker_formats
       meshsteer_mesh_io meshsteer_core
  PRIVATE_DEPS yaml-cpp nlohmann_json::nlohmann_json)

meshsteer_add_test(scene_options_test SRCS scene_options_test.cc DEPS meshsteer_scene)
meshsteer_add_test(scene_scoring_test SRCS scene_scoring_test.cc DEPS meshsteer_scene)
meshsteer_add_test(scene_writer_test SRCS scene_writer_test.cc
                   DEPS meshsteer_scene yaml-cpp opencv_core opencv_videoio)

# Pictures for docs/synthetic-world.md: scene_docs_images OUT_DIR [PRESET ...]
meshsteer_add_executable(scene_docs_images SRCS scene_docs_images.cc
                         DEPS meshsteer_scene opencv_core opencv_imgproc opencv_imgcodecs)

# Developer tool for timing presets: scene_write_tool PRESET|SCENE_FILE OUT_DIR [--overwrite]
meshsteer_add_executable(scene_write_tool SRCS scene_write_tool.cc DEPS meshsteer_scene)

# The two-performer scene (paper's Figure 1) and its horse marker spec in samples/specs.
meshsteer_add_test(scene_two_performers_test SRCS two_performers_test.cc
                   DEPS meshsteer_scene yaml-cpp)
if(TARGET scene_two_performers_test)
  target_compile_definitions(scene_two_performers_test PRIVATE
                             MESHSTEER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
