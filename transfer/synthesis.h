// Stage G (paper 5): assemble a mesh frame from per-part pose and shape predictions.
//
// 1. Greedy alignment (paper 5.1): parts take their predicted rotations; walking the virtual
//    skeleton from the root, each part is placed so that its overlap with the already placed
//    parent matches (translation only, or full Kabsch with `greedy_kabsch`, the paper's way).
// 2. Joint refinement (our stronger form of the block refinement and of the alternating
//    rigid / shape optimisation of paper 5.2): Gauss-Newton over all part rigid transforms and
//    shape coefficients at once, minimising
//        overlap_weight   sum_{pairs (a,b)} sum_{v in O_ab} |y_a(v) - y_b(v)|^2
//      + marker_weight    sum_k w_p(tau_k) |y_p(tau_k) - m_k|^2          (markers in mesh space)
//      + rotation_weight  sum_p L_p^2 |log(R_p R_p+^T)|^2                (predicted rotations)
//      + translation_weight |t_root - t_root+|^2
//      + beta             sum_p sum_i (lambda_pi - lambda+_pi)^2 / sigma_pi^2   (paper eq. 7)
//    with y_p(v) = R_p (mean_p(v) + V_p(v) lambda_p) + t_p and L_p^2 the mean squared radius of
//    part p. Every term is in squared mesh units.
// 3. Blending (paper 5.3): each vertex is the weighted mean of the parts holding it, weights
//    from the hop distance to each part's boundary (w = 0 outside, growing inwards;
//    precomputed, input independent). Parts are not duplicated per limb: the joint solve lets
//    a shared part satisfy all its neighbours at once.
#ifndef MESHSTEER_TRANSFER_SYNTHESIS_H_
#define MESHSTEER_TRANSFER_SYNTHESIS_H_

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "transfer/shape_model.h"

namespace meshsteer {

struct SynthesisOptions {
  int iterations = 4;              // Gauss-Newton iterations (0 = greedy alignment only)
  bool greedy_kabsch = false;      // greedy step aligns rotations too (paper 5.1)
  bool optimize_shape = true;      // shape coefficients free in the refinement
  double overlap_weight = 1.0;     // per overlap constraint vertex
  double marker_weight = 1000.0;   // per marker (if marker constraints are given); measured
  double rotation_weight = 20.0;   // times L_p^2, per part
  double translation_weight = 1.0; // root translation prior
  double beta = 0.01;              // shape prior (paper eq. 7); measured (docs/transfer.md)
  // With marker constraints: after the greedy alignment, move the whole body (all parts and
  // the rotation and root translation priors) by the rigid transform that best fits its marker
  // vertices to the markers, so the priors are relative to a frame all markers agree on.
  // Measured: a clear gain with noisy markers, a slight loss with exact ones; Model turns it on
  // whenever its marker noise is > 0.
  bool register_to_markers = false;
  // Model::SynthesizeFrame: each part's rotation prior is multiplied by
  // (g / e_p)^(2 * rotation_confidence_power), e_p = the leave-one-out RMS of the part's
  // predicted rotation, g = their geometric mean (0 = every part alike; 1 = inverse variance).
  double rotation_confidence_power = 0.0;
  std::string Check() const;
};

// Per-frame predictions and constraints.
struct SynthesisInput {
  std::vector<Eigen::Quaterniond> rotations;   // K: predicted world_from_part rotations
  Eigen::Vector3d root_translation = Eigen::Vector3d::Zero();  // predicted root origin (world)
  std::vector<Eigen::VectorXd> shapes;         // K: predicted coefficients (lambda+), k_p each
  std::vector<double> rotation_confidence;     // K multipliers of rotation_weight (empty = 1)
  // Marker constraints in mesh space: (vertex, world position). Empty = none.
  std::vector<std::pair<int, Eigen::Vector3d>> markers;
};

// Solution of one frame; also the warm start of the next.
struct SynthesisState {
  std::vector<Eigen::Matrix3d> rotations;  // K world_from_part rotations
  std::vector<Eigen::Vector3d> translations;
  std::vector<Eigen::VectorXd> shapes;
};

struct SynthesisReport {
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int iterations = 0;
};

// Blend weights per part and local vertex (normalised: the weights of a vertex sum to 1 over
// the parts holding it). parts[p] sorted vertex lists covering all N vertices.
std::vector<std::vector<double>> ComputeBlendWeights(const std::vector<std::vector<int>>& parts,
                                                     const std::vector<std::vector<int>>& neighbors,
                                                     int num_vertices);

class Synthesizer {
 public:
  Synthesizer() = default;
  // models: K part shape models (vertex lists with overlaps); pairs/overlaps: adjacent parts
  // and shared vertices (Segmentation); parent/order: the virtual skeleton tree;
  // blend_weights from ComputeBlendWeights. `max_constraints_per_overlap` evenly subsamples
  // large overlaps for the solve (the output still blends all overlap vertices).
  Synthesizer(std::vector<PartShapeModel> models,
              const std::vector<std::pair<int, int>>& pairs,
              const std::vector<std::vector<int>>& overlaps, const std::vector<int>& parent,
              const std::vector<int>& order, const std::vector<std::vector<double>>& blend_weights,
              int num_vertices, int max_constraints_per_overlap = 48);

  // Greedy alignment + refinement. `state` receives the solution.
  void Solve(const SynthesisOptions& options, const SynthesisInput& input, SynthesisState* state,
             SynthesisReport* report = nullptr) const;
  // Blended mesh (3 x N) of a solution.
  void Assemble(const SynthesisState& state, Eigen::Matrix3Xd* positions) const;

  int num_parts() const { return static_cast<int>(models_.size()); }
  // Local index of mesh vertex v in part p, or -1.
  int LocalIndex(int part, int vertex) const;

 private:
  struct Pair {
    int a = 0, b = 0;
    std::vector<int> local_a, local_b;  // subsampled constraint vertices
  };
  std::vector<PartShapeModel> models_;  // own copy (the model may move)
  std::vector<Pair> pairs_;
  std::vector<int> parent_, order_, parent_pair_;
  std::vector<std::vector<double>> blend_;
  std::vector<double> radius2_;
  int num_vertices_ = 0;
};

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_SYNTHESIS_H_
