#include "samples/creatures/surface_mesher.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "samples/creatures/mesh_checks.h"

namespace meshsteer::creatures {
namespace {

TEST(SurfaceMesher, SphereIsClosedGenusZeroAndWellShaped) {
  ImplicitBody body(0.01);
  body.Add(ShapePrimitive::Ellipsoid(Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(0.2),
                                     Eigen::Matrix3d::Identity(), 0));
  SurfaceMesherOptions options;
  options.grid_cell_m = 0.02;
  options.target_edge_length_m = 0.03;
  SurfaceMesherSummary summary;
  const TriangleMesh mesh = MeshImplicitSurface(body, options, &summary);
  const MeshTopologyReport topo = CheckTopology(mesh.vertices_m.cols(), mesh.triangles);
  EXPECT_TRUE(topo.IsClosedManifold()) << topo.ToString();
  EXPECT_EQ(topo.euler_characteristic, 2);
  const double r_blend = 0.2;  // single primitive: the blend does not inflate
  for (int v = 0; v < mesh.vertices_m.cols(); ++v) {
    EXPECT_NEAR(mesh.vertices_m.col(v).norm(), r_blend, 1e-6);
  }
  const double volume = SignedVolume(mesh.vertices_m, mesh.triangles);
  EXPECT_NEAR(volume, 4.0 / 3.0 * M_PI * 0.008, 0.01 * 4.0 / 3.0 * M_PI * 0.008);
  const TriangleQualityReport q = MeasureTriangleQuality(mesh.vertices_m, mesh.triangles);
  std::cout << "sphere: " << topo.ToString() << "\n  " << q.ToString() << std::endl;
  EXPECT_GT(q.min_angle_deg, 15.0);
  EXPECT_EQ(CountSelfIntersections(mesh.vertices_m, mesh.triangles), 0);
}

TEST(SurfaceMesher, TwoBlendedCapsulesFormOneComponent) {
  ImplicitBody body(0.01);
  body.Add(ShapePrimitive::RoundCone({0, 0, 0}, {0.3, 0, 0}, 0.05, 0.03, 0));
  body.Add(ShapePrimitive::RoundCone({0.3, 0, 0}, {0.3, 0.3, 0}, 0.03, 0.04, 1));
  SurfaceMesherOptions options;
  options.grid_cell_m = 0.008;
  options.target_edge_length_m = 0.015;
  const TriangleMesh mesh = MeshImplicitSurface(body, options);
  const MeshTopologyReport topo = CheckTopology(mesh.vertices_m.cols(), mesh.triangles);
  EXPECT_TRUE(topo.IsClosedManifold()) << topo.ToString();
  EXPECT_EQ(topo.Genus(), 0);
  EXPECT_GT(SignedVolume(mesh.vertices_m, mesh.triangles), 0.0);
  EXPECT_EQ(CountSelfIntersections(mesh.vertices_m, mesh.triangles), 0);
}

TEST(SurfaceMesher, RoundConeDistanceMatchesCapsule) {
  const ShapePrimitive s = ShapePrimitive::RoundCone({0, 0, 0}, {1, 0, 0}, 0.1, 0.1, 0);
  EXPECT_NEAR(s.Distance({0.5, 0.3, 0}), 0.2, 1e-12);
  EXPECT_NEAR(s.Distance({-0.5, 0, 0}), 0.4, 1e-12);
  EXPECT_NEAR(s.Distance({0.5, 0, 0}), -0.1, 1e-12);
  const ShapePrimitive cone = ShapePrimitive::RoundCone({0, 0, 0}, {1, 0, 0}, 0.2, 0.1, 0);
  EXPECT_NEAR(cone.Distance({-0.5, 0, 0}), 0.3, 1e-12);
  EXPECT_NEAR(cone.Distance({1.5, 0, 0}), 0.4, 1e-12);
}

TEST(SurfaceMesherOptions, CheckRejectsBadValues) {
  SurfaceMesherOptions options;
  EXPECT_NO_THROW(options.Check());
  options.grid_cell_m = 0.0;
  EXPECT_THROW(options.Check(), InputError);
  options = SurfaceMesherOptions();
  options.target_edge_length_m = -1.0;
  EXPECT_THROW(options.Check(), InputError);
  options = SurfaceMesherOptions();
  options.remesh_iterations = -1;
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace meshsteer::creatures
