# samples: the synthetic world (issue 3) and built-in sample data.
#   builtin/    a small procedural tube animation with markers (demo, tests)
#   creatures/  procedural quadruped and biped: skeleton, skinned mesh, gaits, markers
#   render/     software renderer of cameras, creatures, markers and calibration boards
#   scene/      scene assembly and the `meshsteer synth` presets: rig, videos, ground truth
meshsteer_add_library(meshsteer_sample_data
  SRCS builtin/sample_data.cc
  DEPS meshsteer_mesh_io meshsteer_core)
meshsteer_add_test(samples_sample_data_test SRCS builtin/sample_data_test.cc
                   DEPS meshsteer_sample_data)

add_subdirectory(creatures)
add_subdirectory(render)
add_subdirectory(scene)
