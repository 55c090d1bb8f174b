// Checks and measurements of triangle meshes: topology (closed 2-manifold, orientation, genus),
// triangle quality, self-intersections, volume, normals, and the rigid (Kabsch) fit of a point
// set. Used by the creature tests and by anyone validating a generated mesh.
//
// Vertices are 3 x N (metres); triangles 3 x T of vertex indices, counter-clockwise seen from
// outside.
#ifndef MESHSTEER_SAMPLES_CREATURES_MESH_CHECKS_H_
#define MESHSTEER_SAMPLES_CREATURES_MESH_CHECKS_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/rigid3.h"

namespace meshsteer::creatures {

struct MeshTopologyReport {
  int num_vertices = 0;
  int num_edges = 0;
  int num_triangles = 0;
  int boundary_edges = 0;       // edges with one triangle
  int non_manifold_edges = 0;   // edges with three or more triangles
  int misoriented_edges = 0;    // two triangles traversing the edge in the same direction
  int non_manifold_vertices = 0;  // vertex whose triangles form more than one fan
  int unused_vertices = 0;      // vertices in no triangle
  int degenerate_triangles = 0;  // repeated vertex index
  int num_components = 0;       // connected components of the triangles (via shared edges)
  int euler_characteristic = 0;  // V - E + F over used vertices

  // Closed, consistently oriented, manifold, one component.
  bool IsClosedManifold() const;
  // Genus of a closed connected orientable surface, (2 - chi) / 2.
  int Genus() const { return (2 - euler_characteristic) / 2; }
  std::string ToString() const;
};

MeshTopologyReport CheckTopology(int num_vertices, const Eigen::Matrix3Xi& triangles);

struct TriangleQualityReport {
  double min_angle_deg = 0.0;       // smallest interior angle of any triangle
  double mean_min_angle_deg = 0.0;  // mean over triangles of their smallest angle
  double fraction_below_10_deg = 0.0;  // triangles whose smallest angle is below 10 degrees
  double fraction_below_20_deg = 0.0;
  double fraction_below_30_deg = 0.0;
  double min_edge_m = 0.0;
  double mean_edge_m = 0.0;
  double max_edge_m = 0.0;
  std::string ToString() const;
};

TriangleQualityReport MeasureTriangleQuality(const Eigen::Matrix3Xd& vertices_m,
                                             const Eigen::Matrix3Xi& triangles);

// Number of intersecting triangle pairs. Pairs that share an edge are skipped; pairs that share
// one vertex are tested for crossings away from it (the edge opposite the shared vertex against
// the other triangle). A uniform grid over triangle bounding boxes keeps it near-linear.
// Up to `max_reported` offending pairs are written to `pairs` if given.
int CountSelfIntersections(const Eigen::Matrix3Xd& vertices_m, const Eigen::Matrix3Xi& triangles,
                           std::vector<std::pair<int, int>>* pairs = nullptr,
                           int max_reported = 16);

// Signed enclosed volume (cubic metres): positive for outward-facing triangles.
double SignedVolume(const Eigen::Matrix3Xd& vertices_m, const Eigen::Matrix3Xi& triangles);

// Area-weighted unit vertex normals, 3 x N.
Eigen::Matrix3Xd VertexNormals(const Eigen::Matrix3Xd& vertices_m,
                               const Eigen::Matrix3Xi& triangles);

// Vertex adjacency (sorted neighbour lists) of a triangle mesh.
std::vector<std::vector<int>> VertexNeighbours(int num_vertices,
                                               const Eigen::Matrix3Xi& triangles);

struct RigidFitResult {
  Rigid3 target_from_source;
  double rms_m = 0.0;  // sqrt(mean over points of |target - T source|^2), metres
};

// Least-squares rigid transform (Kabsch, no scale) taking source onto target; both 3 x N with
// corresponding columns, N >= 3.
RigidFitResult FitRigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target);

}  // namespace meshsteer::creatures

#endif  // MESHSTEER_SAMPLES_CREATURES_MESH_CHECKS_H_
