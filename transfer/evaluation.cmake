# transfer/evaluation: error metrics (DESIGN.md "Evaluation"), the baselines (nearest frame,
# global ridge) and the held-out protocols (loo, blockK). Included from transfer/CMakeLists.txt.
meshsteer_add_library(meshsteer_evaluation
  SRCS
    evaluation.cc
    baselines.cc
    heldout.cc
  DEPS meshsteer_mesh_io meshsteer_core Eigen3::Eigen nlohmann_json::nlohmann_json)

meshsteer_add_test(transfer_evaluation_test SRCS evaluation_test.cc DEPS meshsteer_evaluation)
meshsteer_add_test(transfer_baselines_test SRCS baselines_test.cc DEPS meshsteer_evaluation)
meshsteer_add_test(transfer_heldout_test SRCS heldout_test.cc DEPS meshsteer_evaluation)
# Real data (skips without ../shared/data): DESIGN.md's reference baseline figures on the
# Sumner horse (unpacked from its .tar.xz into a temporary folder with cmake -E tar).
meshsteer_add_test(transfer_heldout_real_data_test SRCS heldout_real_data_test.cc
                   DEPS meshsteer_evaluation LABELS real_data)
if(TARGET transfer_heldout_real_data_test)
  target_compile_definitions(transfer_heldout_real_data_test
                             PRIVATE MESHSTEER_CMAKE_COMMAND="${CMAKE_COMMAND}")
endif()
