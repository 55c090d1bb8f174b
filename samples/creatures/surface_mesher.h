// Polygonisation of an implicit surface into one closed, well-shaped triangle mesh.
//
// Marching tetrahedra (6 Kuhn tetrahedra per grid cube, narrow band from a 4x coarser grid)
// gives a closed, consistently oriented 2-manifold: the zero set of the piecewise-linear
// interpolant (grid values exactly 0 are nudged positive). Isotropic remeshing (Botsch & Kobbelt
// 2004: split long edges, collapse short ones under the link condition, valence flips, tangential
// relaxation, projection back onto the implicit surface) then makes the triangles nearly
// equilateral at the target edge length; a few Delaunay flip passes finish. Every operation is
// rejected if it would turn a face against the implicit surface's normal, so the result stays an
// embedded 2-manifold of the topology the grid resolved.
#ifndef MESHSTEER_SAMPLES_CREATURES_SURFACE_MESHER_H_
#define MESHSTEER_SAMPLES_CREATURES_SURFACE_MESHER_H_

#include <Eigen/Core>

#include "samples/creatures/implicit_surface.h"

namespace meshsteer::creatures {

// A triangle mesh. Vertices 3 x N (metres, model frame); triangles 3 x T (vertex indices),
// counter-clockwise seen from outside (normals point out).
struct TriangleMesh {
  Eigen::Matrix3Xd vertices_m;
  Eigen::Matrix3Xi triangles;
};

struct SurfaceMesherOptions {
  // Marching-tetrahedra grid spacing (metres). Must resolve the thinnest part (about a third
  // of its radius or finer).
  double grid_cell_m = 0.01;
  // Target edge length of the final mesh (metres); used when target_vertices is 0.
  double target_edge_length_m = 0.02;
  // If > 0: the target edge length is chosen for about this many vertices, from the area of
  // the marching-tetrahedra mesh (equilateral triangles: N ~ area / (0.866 L^2)).
  int target_vertices = 0;
  // Rounds of split / collapse / flip / relax.
  int remesh_iterations = 8;
  // Final passes of Delaunay (opposite-angle) flips, each followed by a relaxation.
  int delaunay_passes = 3;
  // Newton steps when projecting a vertex onto the surface.
  int projection_iterations = 2;

  // Throws InputError on non-positive sizes or negative counts.
  void Check() const;
};

struct SurfaceMesherSummary {
  Eigen::Vector3i grid_size = Eigen::Vector3i::Zero();  // grid points per axis
  int grid_points_evaluated = 0;  // exact evaluations (the rest filled from the coarse band)
  int marching_vertices = 0;
  int marching_triangles = 0;
  double target_edge_length_m = 0.0;  // the edge length used
  double area_m2 = 0.0;               // area of the marching-tetrahedra mesh
  int splits = 0;
  int collapses = 0;
  int flips = 0;
  int num_vertices = 0;
  int num_triangles = 0;
  double grid_time_s = 0.0;
  double remesh_time_s = 0.0;
};

// Meshes the zero set of f inside f.Bounds(). Throws InputError if the options are invalid or
// the surface does not fit strictly inside the bounds.
TriangleMesh MeshImplicitSurface(const ImplicitSurface& f, const SurfaceMesherOptions& options,
                                 SurfaceMesherSummary* summary = nullptr);

}  // namespace meshsteer::creatures

#endif  // MESHSTEER_SAMPLES_CREATURES_SURFACE_MESHER_H_
