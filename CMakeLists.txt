cmake_minimum_required(VERSION 3.25)
project(meshsteer VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(MESHSTEER_BUILD_TESTS "Build the unit and integration tests" ON)
option(MESHSTEER_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(MESHSTEER_BUILD_BENCHMARKS "Build Google Benchmark programs" ON)
option(MESHSTEER_WERROR "Treat compiler warnings as errors (CI)" OFF)
set(MESHSTEER_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
if(MESHSTEER_SANITIZE MATCHES "address")
  # Eigen stops trusting glibc's 16-byte malloc alignment under ASan and then frees with its
  # hand-made aligned free, while Debian's uninstrumented static Ceres (and any inline Eigen
  # allocator the linker takes from it) allocates with plain malloc: a heap-buffer-overflow or
  # bad-free when one side allocates and the other frees. ASan's malloc is 16-byte aligned on
  # x86_64 too, so every translation unit keeps glibc's rule, as Ceres does.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
set(MESHSTEER_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data"
    CACHE PATH "Folder of real third-party data (optional; tests skip without it)")

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(MeshsteerHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d aruco)
# Once, here: Debian's apriltag export set cannot be imported again in a second folder.
find_package(apriltag REQUIRED)
find_package(Ceres REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
# cpp-httplib (Debian's libcpp-httplib-dev: a shared library, pkg-config only): meshsteer live's view.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
if(MESHSTEER_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(MESHSTEER_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Stages bottom to top: each subdirectory's libraries link only the stages above it in this list.
add_subdirectory(core)
add_subdirectory(calib)
add_subdirectory(vision)
add_subdirectory(transfer)
add_subdirectory(samples)
add_subdirectory(tests)
add_subdirectory(apps)
