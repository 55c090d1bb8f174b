// Stage E (paper 4.4): a linear shape model per part, x_hat = mean + modes * lambda.
//
// Every frame of a part is rigidly aligned to the part's mean shape (generalised Procrustes,
// starting from the rest shape), then PCA over frames. Coordinates are part-local: the mean
// shape is centred at the origin, so world positions of the part's vertices in frame f are
// world_from_part[f] * (mean + modes * coefficients[f]) (3n-vectors ordered x0 y0 z0 x1 ...).
#ifndef MESHSTEER_TRANSFER_SHAPE_MODEL_H_
#define MESHSTEER_TRANSFER_SHAPE_MODEL_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/rigid3.h"

namespace meshsteer {

struct ShapeModelOptions {
  int max_modes = 5;                 // cap on k per part
  double variance_fraction = 0.99;   // keep the fewest modes explaining this much
  int procrustes_iterations = 2;     // re-alignments to the mean shape
  std::string Check() const;
};

struct PartShapeModel {
  std::vector<int> vertices;   // n mesh vertices of the part (with overlaps), sorted
  Eigen::VectorXd mean;        // 3n, part-local, centred (units of the mesh)
  Eigen::MatrixXd modes;       // 3n x k, orthonormal columns
  Eigen::VectorXd variances;   // k: sigma_i^2 of the modes (mesh units^2)
  double explained = 1.0;      // fraction of the aligned shape variance the k modes explain
  // Rest position of the part-local origin: world_from_part of the rest pose is a pure
  // translation by this (mesh units).
  Eigen::Vector3d rest_origin = Eigen::Vector3d::Zero();

  int num_vertices() const { return static_cast<int>(vertices.size()); }
  int num_modes() const { return static_cast<int>(modes.cols()); }
  // Part-local positions for coefficients (k), 3 x n.
  Eigen::Matrix3Xd Shape(const Eigen::VectorXd& coefficients) const;
};

// Per part, the fitted per-frame poses and shape coefficients of the training frames.
struct PartTrainingFit {
  std::vector<Rigid3> world_from_part;        // F
  std::vector<Eigen::VectorXd> coefficients;  // F, each k
};

// Builds one model per vertex set (`parts`, sorted vertex lists) from the frames (3 x N) and
// the rest mesh (3 x N). Fills `fits` (one per part) if non-null. Throws InputError if a part
// has fewer than 3 vertices or is degenerate (all its vertices collinear at rest).
std::vector<PartShapeModel> BuildShapeModels(const ShapeModelOptions& options,
                                             const Eigen::Matrix3Xd& rest,
                                             const std::vector<Eigen::Matrix3Xd>& frames,
                                             const std::vector<std::vector<int>>& parts,
                                             std::vector<PartTrainingFit>* fits);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_SHAPE_MODEL_H_
