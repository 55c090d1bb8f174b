# samples/creatures: procedural creatures and gaits (issue 3). A skeleton and one closed,
# skinned mesh per creature (implicit solids -> marching tetrahedra -> isotropic remeshing),
# pose-dependent shape changes, gaits, and markers on the skin.
meshsteer_add_library(meshsteer_creatures
  SRCS
    creature.cc
    gait.cc
    implicit_surface.cc
    markers.cc
    mesh_checks.cc
    skeleton.cc
    surface_mesher.cc
  DEPS meshsteer_core Eigen3::Eigen)

meshsteer_add_test(creatures_mesh_test SRCS surface_mesher_test.cc mesh_checks_test.cc
                   DEPS meshsteer_creatures)
meshsteer_add_test(creatures_test SRCS creature_test.cc gait_test.cc markers_test.cc
                   DEPS meshsteer_creatures)
meshsteer_add_benchmark(creatures_benchmark SRCS creatures_benchmark.cc
                        DEPS meshsteer_creatures)
