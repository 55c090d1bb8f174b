# Shared test library: seeded main, data paths, broken-file generator.
if(MESHSTEER_BUILD_TESTS)
  add_library(meshsteer_testing STATIC testing/testing.cc testing/gtest_main.cc)
  target_include_directories(meshsteer_testing PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(meshsteer_testing PUBLIC GTest::gtest GTest::gmock Eigen3::Eigen)
  target_compile_definitions(meshsteer_testing
                             PRIVATE MESHSTEER_SHARED_DATA_DIR="${MESHSTEER_SHARED_DATA_DIR}")
  _meshsteer_common(meshsteer_testing)
endif()
