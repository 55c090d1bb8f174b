# transfer back end: the paper's method, stages A to G (METHOD.md), and the trained model.
# Included from transfer/CMakeLists.txt.
meshsteer_add_library(meshsteer_transfer
  SRCS
    rigid_fit.cc
    marker_spec.cc
    segmentation.cc
    skeleton.cc
    shape_model.cc
    pose_features.cc
    pose_adaption.cc
    regression.cc
    marker_prior.cc
    synthesis.cc
    marker_fill.cc
    model.cc
  DEPS meshsteer_mesh_io meshsteer_core Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp)

# The model as a held-out evaluation method (links the evaluation library).
meshsteer_add_library(meshsteer_transfer_heldout
  SRCS model_heldout.cc
  DEPS meshsteer_transfer meshsteer_evaluation)

# Measurement program for the figures in docs/ (not a test: it needs ../shared/data).
meshsteer_add_executable(transfer_backend_measure SRCS backend_measure.cc
                         DEPS meshsteer_transfer_heldout meshsteer_mesh_io)

# Unit tests on synthetic ground truth (the procedural finger of backend_test_util.h).
foreach(component rigid_fit marker_spec segmentation skeleton shape_model pose_features
                  pose_adaption regression marker_prior synthesis marker_fill model)
  meshsteer_add_test(transfer_${component}_test SRCS ${component}_test.cc DEPS meshsteer_transfer)
endforeach()

meshsteer_add_benchmark(transfer_model_benchmark SRCS model_benchmark.cc DEPS meshsteer_transfer)
if(TARGET transfer_model_benchmark)
  target_compile_definitions(transfer_model_benchmark
                             PRIVATE MESHSTEER_SHARED_DATA_DIR="${MESHSTEER_SHARED_DATA_DIR}")
endif()

# Real data (skips without ../shared/data): the Sumner horse, unpacked with cmake -E tar.
meshsteer_add_test(transfer_model_real_data_test SRCS model_real_data_test.cc
                   DEPS meshsteer_transfer_heldout LABELS real_data)
if(TARGET transfer_model_real_data_test)
  target_compile_definitions(transfer_model_real_data_test
                             PRIVATE MESHSTEER_CMAKE_COMMAND="${CMAKE_COMMAND}")
endif()
