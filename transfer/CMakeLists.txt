# transfer: mesh sequences and their file formats (more stages follow).

# -- mesh sequences and mesh file formats (OBJ/PLY/OFF frame folders, glTF, PC2) --
meshsteer_add_library(meshsteer_mesh_io
  SRCS
    mesh_sequence.cc
    mesh_io.cc
    mesh_text_formats.cc
    pc2_format.cc
    gltf_format.cc  # compiles tinygltf (TINYGLTF_IMPLEMENTATION) without image decoding
  DEPS meshsteer_core Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

meshsteer_add_test(transfer_mesh_sequence_test SRCS mesh_sequence_test.cc DEPS meshsteer_mesh_io)
meshsteer_add_test(transfer_mesh_io_test SRCS mesh_io_test.cc
                   DEPS meshsteer_mesh_io nlohmann_json::nlohmann_json)
meshsteer_add_test(transfer_mesh_io_bad_input_test SRCS mesh_io_bad_input_test.cc
                   DEPS meshsteer_mesh_io)
# Real data (skips without ../shared/data); OpenMesh reads our output as an independent check.
meshsteer_add_test(transfer_mesh_io_real_data_test SRCS mesh_io_real_data_test.cc
                   DEPS meshsteer_mesh_io OpenMeshCore LABELS real_data)
if(TARGET transfer_mesh_io_real_data_test)
  target_compile_definitions(transfer_mesh_io_real_data_test
                             PRIVATE MESHSTEER_CMAKE_COMMAND="${CMAKE_COMMAND}")
  # GCC 12 false positive inside OpenMesh's property containers (std::vector<VectorT>).
  target_compile_options(transfer_mesh_io_real_data_test
                         PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
endif()

meshsteer_add_fuzzer(transfer_mesh_fuzz SRCS mesh_fuzz.cc DEPS meshsteer_mesh_io)
meshsteer_add_benchmark(transfer_mesh_io_benchmark SRCS mesh_io_benchmark.cc
                        DEPS meshsteer_mesh_io)
if(TARGET transfer_mesh_io_benchmark)
  target_compile_definitions(transfer_mesh_io_benchmark
                             PRIVATE MESHSTEER_SHARED_DATA_DIR="${MESHSTEER_SHARED_DATA_DIR}")
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/evaluation.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/backend.cmake)
