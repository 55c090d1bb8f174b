# apps: the meshsteer program. main.cc parses the command line; each command is a function.
meshsteer_add_library(meshsteer_commands
  SRCS
    convert.cc
    demo.cc
    eval.cc
    file_kind.cc
    info.cc
    progress_bar.cc
    synth.cc
  DEPS meshsteer_marker_formats meshsteer_mesh_io meshsteer_evaluation meshsteer_calib
       meshsteer_sample_data meshsteer_scene)

meshsteer_add_executable(meshsteer SRCS main.cc DEPS meshsteer_commands CLI11::CLI11)

meshsteer_add_test(apps_commands_test SRCS commands_test.cc DEPS meshsteer_commands)
if(TARGET apps_commands_test)
  target_compile_definitions(apps_commands_test PRIVATE MESHSTEER_BINARY="$<TARGET_FILE:meshsteer>")
  add_dependencies(apps_commands_test meshsteer)
endif()
