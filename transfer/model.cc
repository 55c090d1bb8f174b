#include "transfer/model.h"

#include "transfer/marker_fill.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {

std::string TrainOptions::Check() const {
  std::string why = segmentation.Check() + shape.Check() + features.Check() + regression.Check() +
                    adaption.Check() + synthesis.Check() + marker_prior.Check();
  if (!(up.norm() > 0) || !up.allFinite()) why += "up must be a non-zero vector; ";
  if (!features.positions && !features.lengths && !features.angles && !features.directions)
    why += "at least one feature group must be enabled; ";
  if (max_constraints_per_overlap < 1) why += "max_constraints_per_overlap must be >= 1; ";
  if (!(marker_noise >= 0) || !std::isfinite(marker_noise))
    why += "marker_noise must be finite and >= 0 (sigma per coordinate, mesh units); ";
  if (!(noisy_marker_weight > 0) || !std::isfinite(noisy_marker_weight))
    why += "noisy_marker_weight must be finite and > 0; ";
  return why;
}

namespace {

// Driving motions far from the training poses make the linear regression extrapolate shape
// coefficients without limit, which explodes the parts (measured: real horse mocap steering
// the Sumner horse gave 700 % edge error). Coefficients beyond kShapeBound standard deviations
// (Mahalanobis norm over the part's modes) are scaled back onto that ellipsoid; training poses
// stay well inside it.
constexpr double kShapeBound = 2.0;

Eigen::VectorXd BoundedShapeCoefficients(const Eigen::VectorXd& c, const Eigen::VectorXd& variances) {
  if (c.size() == 0 || variances.size() != c.size()) return c;
  double m2 = 0.0;
  for (Eigen::Index i = 0; i < c.size(); ++i)
    if (variances[i] > 0) m2 += c[i] * c[i] / variances[i];
  const double bound = kShapeBound * std::sqrt(static_cast<double>(c.size()));
  const double m = std::sqrt(m2);
  return m > bound ? Eigen::VectorXd(c * (bound / m)) : c;
}

Eigen::Matrix3Xd VirtualMarkers(const Eigen::Matrix3Xd& mesh, const std::vector<int>& vertices) {
  Eigen::Matrix3Xd m(3, vertices.size());
  for (size_t k = 0; k < vertices.size(); ++k) m.col(k) = mesh.col(vertices[k]);
  return m;
}

// Angle between the reference edge and each limb's first edge, per frame (F x L).
Eigen::MatrixXd LimbAngles(const MarkerGraph& graph, const std::vector<Eigen::Matrix3Xd>& frames) {
  Eigen::MatrixXd a(frames.size(), graph.limbs.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    const Eigen::Vector3d ref = frames[f].col(graph.reference.second) - frames[f].col(graph.reference.first);
    for (size_t l = 0; l < graph.limbs.size(); ++l) {
      const Eigen::Vector3d e = frames[f].col(graph.limbs[l][1]) - frames[f].col(graph.limbs[l][0]);
      a(f, l) = std::atan2(ref.cross(e).norm(), ref.dot(e));
    }
  }
  return a;
}

// Marker noise sigma per coordinate from synchronized training pairs: the residual of each
// marker against its vertex, in the body frame of the vertices (so a marker's constant offset
// from its vertex on the skin moves with the body), minus each marker's mean residual.
double EstimateMarkerNoise(const std::vector<Eigen::Matrix3Xd>& markers,
                           const std::vector<Eigen::Matrix3Xd>& virtual_markers,
                           const std::pair<int, int>& reference, const Eigen::Vector3d& up) {
  const int t_count = static_cast<int>(markers.size());
  if (t_count < 2) return 0.0;
  const int m = static_cast<int>(markers[0].cols());
  std::vector<Eigen::Matrix3Xd> residual(t_count);
  Eigen::Matrix3Xd mean = Eigen::Matrix3Xd::Zero(3, m);
  for (int t = 0; t < t_count; ++t) {
    Rigid3 body;
    if (!ComputeBodyFrame(virtual_markers[t], reference, up, &body)) body = Rigid3();
    const Eigen::Matrix3d body_from_world = body.rotation.conjugate().toRotationMatrix();
    residual[t] = body_from_world * (markers[t] - virtual_markers[t]);
    mean += residual[t];
  }
  mean /= t_count;
  double sse = 0.0;
  for (int t = 0; t < t_count; ++t) sse += (residual[t] - mean).squaredNorm();
  return std::sqrt(sse / (3.0 * m * (t_count - 1)));
}

std::string Join(const MarkerSpec& spec, const std::vector<int>& path) {
  std::string s;
  for (size_t i = 0; i < path.size(); ++i) s += (i ? " -> " : "") + spec.names[path[i]];
  return s;
}

}  // namespace

MarkerGraph DeriveMarkerGraph(const MarkerSpec& spec, const std::vector<int>& labels,
                              const VirtualSkeleton& skeleton,
                              const std::vector<Eigen::Matrix3Xd>& frames, double diagonal,
                              const Eigen::Vector3d& up_in) {
  const int m = spec.num_markers();
  if (m < 2) ThrowInputError("marker spec", "", "at least 2 markers are needed (a reference edge)");
  const Eigen::Vector3d up = up_in.normalized();
  std::vector<int> part(m), hops(m);
  for (int k = 0; k < m; ++k) {
    part[k] = labels[spec.vertices[k]];
    hops[k] = skeleton.Hops(part[k], skeleton.root);
  }
  MarkerGraph graph;
  if (spec.reference) {
    graph.reference = *spec.reference;
  } else {
    double best = std::numeric_limits<double>::infinity();
    bool found = false;
    for (int max_hops = 0; max_hops <= skeleton.num_parts() && !found; ++max_hops) {
      for (int a = 0; a < m; ++a)
        for (int b = a + 1; b < m; ++b) {
          if (hops[a] > max_hops || hops[b] > max_hops) continue;
          double mean = 0.0, sq = 0.0, horizontal = 0.0;
          for (const auto& fr : frames) {
            const Eigen::Vector3d e = fr.col(b) - fr.col(a);
            const double l = e.norm();
            mean += l;
            sq += l * l;
            horizontal += (e - e.dot(up) * up).norm();
          }
          const double n = static_cast<double>(frames.size());
          mean /= n;
          horizontal /= n;
          if (mean < 0.05 * diagonal || horizontal < 0.5 * mean) continue;
          const double rel_sd = std::sqrt(std::max(0.0, sq / n - mean * mean)) / mean;
          // Prefer rigid and long edges.
          const double score = rel_sd - 0.01 * mean / diagonal;
          if (score < best) {
            best = score;
            graph.reference = {a, b};
            found = true;
          }
        }
    }
    if (!found)
      ThrowInputError("marker spec", "", "cannot derive a reference edge: no pair of markers is "
                                         "far enough apart horizontally; give 'reference'");
  }
  if (!spec.limbs.empty()) {
    graph.limbs = spec.limbs;
  } else {
    const auto [ra, rb] = graph.reference;
    for (int k = 0; k < m; ++k) {
      if (k == ra || k == rb) continue;
      const int ha = skeleton.Hops(part[k], part[ra]), hb = skeleton.Hops(part[k], part[rb]);
      const double da = (frames[0].col(k) - frames[0].col(ra)).norm();
      const double db = (frames[0].col(k) - frames[0].col(rb)).norm();
      const int from = (ha < hb || (ha == hb && da <= db)) ? ra : rb;
      graph.limbs.push_back({from, k});
    }
  }
  return graph;
}

Model TrainModelFromFrames(const TrainOptions& options, const MeshTopology& topology,
                           const Eigen::Matrix3Xd& rest, const std::vector<Eigen::Matrix3Xd>& meshes,
                           const std::vector<Eigen::Matrix3Xd>& marker_frames_in,
                           const MarkerSpec& spec_in, TrainReport* report,
                           const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("training options", "", why);
  const int n = static_cast<int>(rest.cols());
  const int f_count = static_cast<int>(meshes.size());
  if (f_count < 3)
    ThrowInputError("mesh sequence", "", "training needs at least 3 mesh frames, found " +
                                             std::to_string(f_count));
  for (int f = 0; f < f_count; ++f) {
    if (meshes[f].cols() != n)
      ThrowInputError("mesh sequence", AtFrame(f + 1), "vertex count differs from the rest mesh");
    if (FirstNonFiniteColumn(meshes[f]) >= 0)
      ThrowInputError("mesh sequence", AtFrame(f + 1), "non-finite vertex coordinates");
  }
  if (FirstNonFiniteColumn(rest) >= 0) ThrowInputError("mesh sequence", "rest", "non-finite rest mesh");
  ValidateTopology(topology, n, "mesh sequence", "");
  CheckMarkerSpec(spec_in, n, "marker spec");
  const int m = spec_in.num_markers();
  for (size_t j = 0; j < marker_frames_in.size(); ++j)
    if (marker_frames_in[j].cols() != m)
      ThrowInputError("markers", AtFrame(j + 1), "expected " + std::to_string(m) + " markers");
  if (options.synchronized && static_cast<int>(marker_frames_in.size()) != f_count)
    ThrowInputError("markers", "", "synchronized training needs one marker frame per mesh frame: " +
                                       std::to_string(marker_frames_in.size()) + " marker frames, " +
                                       std::to_string(f_count) + " mesh frames");
  // Usable marker frames: all markers finite.
  std::vector<int> usable;
  for (size_t j = 0; j < marker_frames_in.size(); ++j)
    if (marker_frames_in[j].allFinite()) usable.push_back(static_cast<int>(j));
  if (usable.size() < 3)
    ThrowInputError("markers", "", "fewer than 3 marker frames have every spec marker (found " +
                                       std::to_string(usable.size()) + "): NaN or missing markers");
  const double diagonal = BoundingBoxDiagonal(rest);
  {
    double motion = 0.0;
    for (int j : usable)
      motion = std::max(motion, (marker_frames_in[j] - marker_frames_in[usable[0]]).cwiseAbs().maxCoeff());
    if (!(motion > 1e-9 * std::max(diagonal, 1e-300)))
      ThrowInputError("markers", "", "the markers are constant in time: nothing to learn from");
  }
  TrainReport rep;
  rep.num_mesh_frames = f_count;
  rep.num_marker_frames = static_cast<int>(marker_frames_in.size());
  rep.num_vertices = n;
  rep.diagonal = diagonal;

  auto sub_progress = [&](double lo, double hi) -> ProgressCallback {
    if (!progress) return {};
    return [&progress, lo, hi](double f, const std::string& stage) { progress(lo + (hi - lo) * f, stage); };
  };
  Model model;
  model.num_vertices = n;
  model.topology = topology;
  model.rest = rest;
  model.up = options.up.normalized();
  model.features = options.features;
  model.synthesis = options.synthesis;
  model.max_constraints_per_overlap = options.max_constraints_per_overlap;
  model.markers_in_mesh_space = options.synchronized;
  model.noisy_marker_weight = options.noisy_marker_weight;

  // A. Segmentation.
  const auto neighbors = VertexNeighbors(topology, n);
  Segmentation seg = SegmentNearRigidParts(options.segmentation, rest, meshes, neighbors,
                                           &rep.segmentation, sub_progress(0.0, 0.6));
  model.labels = seg.labels;
  model.adjacent_pairs = seg.adjacent_pairs;
  model.overlaps = seg.overlaps;
  // E. Shape models (and the per-frame part poses).
  ReportProgress(progress, 0.6, "shape models");
  std::vector<PartTrainingFit> fits;
  model.parts = BuildShapeModels(options.shape, rest, meshes, seg.parts, &fits);
  // B. Virtual skeleton.
  ReportProgress(progress, 0.75, "skeleton");
  model.skeleton = BuildVirtualSkeleton(seg, FitPartMotions(rest, meshes, seg.parts), rest);
  const int k = seg.num_parts();

  // Training marker frames for the regression: the given markers (synchronized) or the mesh's
  // own virtual markers.
  std::vector<Eigen::Matrix3Xd> train_markers;
  std::vector<int> train_mesh_frames;
  if (options.synchronized) {
    for (int j : usable) {
      train_markers.push_back(marker_frames_in[j]);
      train_mesh_frames.push_back(j);
    }
  } else {
    for (int f = 0; f < f_count; ++f) {
      train_markers.push_back(VirtualMarkers(meshes[f], spec_in.vertices));
      train_mesh_frames.push_back(f);
    }
  }
  // Marker graph.
  model.spec = spec_in;
  rep.graph_derived = !spec_in.reference || spec_in.limbs.empty();
  model.graph = DeriveMarkerGraph(spec_in, seg.labels, model.skeleton, train_markers, diagonal, model.up);
  model.spec.reference = model.graph.reference;
  model.spec.limbs = model.graph.limbs;
  // The template body frame: synchronized training only (measured: unsynchronised training,
  // whose variance adaption works per feature, does worse with it on the finger test).
  model.features.template_body_frame = options.features.template_body_frame && options.synchronized;
  if (model.features.template_body_frame) FitBodyTemplate(train_markers, model.up, &model.graph);

  // C. Features; pose parameters of the mesh frames.
  ReportProgress(progress, 0.8, "regression");
  const Eigen::MatrixXd x = PoseFeatureMatrix(options.features, model.graph, model.up, train_markers);
  const int t_count = static_cast<int>(train_markers.size());
  std::vector<Rigid3> bodies(t_count);
  for (int t = 0; t < t_count; ++t)
    if (!ComputeBodyFrame(train_markers[t], model.graph, model.up, &bodies[t]))
      ThrowInputError("markers", AtFrame(t + 1), "cannot form the body frame from the reference edge");
  model.mean_body_rotations.resize(k);
  int num_shape = 0;
  for (const auto& p : model.parts) num_shape += p.num_modes();
  Eigen::MatrixXd y(t_count, 3 * k + 3 + num_shape);
  std::vector<RidgeGroup> groups;
  for (int p = 0; p < k; ++p) {
    std::vector<Eigen::Quaterniond> rel;
    for (int t = 0; t < t_count; ++t)
      rel.push_back(bodies[t].rotation.conjugate() * fits[p].world_from_part[train_mesh_frames[t]].rotation);
    model.mean_body_rotations[p] = MeanRotation(rel);
    for (int t = 0; t < t_count; ++t)
      y.block<1, 3>(t, 3 * p) = RotationLog(rel[t] * model.mean_body_rotations[p].conjugate()).transpose();
    groups.push_back({3 * p, 3});
  }
  const int root = model.skeleton.root;
  for (int t = 0; t < t_count; ++t)
    y.block<1, 3>(t, 3 * k) = (bodies[t].rotation.conjugate() *
                               (fits[root].world_from_part[train_mesh_frames[t]].translation -
                                bodies[t].translation)).transpose();
  groups.push_back({3 * k, 3});
  int col = 3 * k + 3;
  for (int p = 0; p < k; ++p) {
    const int km = model.parts[p].num_modes();
    for (int t = 0; t < t_count; ++t)
      if (km > 0) y.block(t, col, 1, km) = fits[p].coefficients[train_mesh_frames[t]].transpose();
    if (km > 0) groups.push_back({col, km});
    col += km;
  }
  // Marker noise: given, or estimated from the synchronized markers against their vertices.
  model.marker_noise = options.marker_noise;
  if (options.synchronized && options.marker_noise == 0 && options.estimate_marker_noise) {
    std::vector<Eigen::Matrix3Xd> on_mesh;
    for (int j : train_mesh_frames) on_mesh.push_back(VirtualMarkers(meshes[j], spec_in.vertices));
    model.marker_noise = EstimateMarkerNoise(train_markers, on_mesh, model.graph.reference, model.up);
    // Rounding-level residuals (markers taken from the mesh) count as exact.
    if (model.marker_noise < 1e-9 * diagonal) model.marker_noise = 0.0;
    rep.marker_noise_estimated = true;
  }
  rep.marker_noise = model.marker_noise;
  // The prior on the driving markers: the training markers in their body frames.
  model.marker_prior_options = options.marker_prior;
  if (options.synchronized) {
    std::vector<Eigen::Matrix3Xd> local(t_count);
    for (int t = 0; t < t_count; ++t)
      local[t] = bodies[t].rotation.conjugate().toRotationMatrix() *
                 (train_markers[t].colwise() - bodies[t].translation);
    model.marker_prior.Fit(std::move(local), model.marker_noise);
  }
  rep.marker_prior_frames = static_cast<int>(model.marker_prior.frames_.size());
  rep.marker_prior_neighbours = options.marker_prior.neighbours;
  // F. Regression (errors-in-variables when the markers are noisy).
  if (model.marker_noise > 0) {
    const Eigen::MatrixXd noise = PoseFeatureNoiseCovariance(options.features, model.graph,
                                                             model.up, train_markers,
                                                             model.marker_noise);
    model.regression.Fit(options.regression, x, y, groups, noise);
  } else {
    model.regression.Fit(options.regression, x, y, groups);
  }
  rep.num_training_pairs = t_count;

  // D. Pose adaption (unsynchronised).
  if (!options.synchronized) {
    ReportProgress(progress, 0.9, "pose adaption");
    std::vector<Eigen::Matrix3Xd> mocap;
    for (int j : usable) mocap.push_back(marker_frames_in[j]);
    const Eigen::MatrixXd xm = PoseFeatureMatrix(options.features, model.graph, model.up, mocap);
    double step = 0.0;
    for (int f = 0; f + 1 < f_count; ++f) step += (meshes[f + 1] - meshes[f]).norm();
    step /= (f_count - 1);
    // A loop: the last frame is about one step before the first (the Sumner gallop: 1.6 steps).
    const bool cyclic = (meshes[f_count - 1] - meshes[0]).norm() < 2.0 * step;
    model.adaption = AdaptPose(options.adaption, LimbAngles(model.graph, train_markers),
                               LimbAngles(model.graph, mocap), x, xm, cyclic, &rep.adaption);
    for (int& i : rep.adaption.mapping) i = train_mesh_frames[i];
  }
  model.Finalize();

  // Report.
  rep.root_part = root;
  rep.parts.resize(k);
  for (int p = 0; p < k; ++p) {
    PartReport& pr = rep.parts[p];
    pr.core_vertices = static_cast<int>(seg.core[p].size());
    pr.vertices = model.parts[p].num_vertices();
    pr.parent = model.skeleton.parent[p];
    pr.shape_modes = model.parts[p].num_modes();
    pr.explained_variance = model.parts[p].explained;
    pr.rotation_loo_deg = model.regression.group_loo_rms()[p] * 180.0 / M_PI;
    for (int mk = 0; mk < m; ++mk)
      if (seg.labels[spec_in.vertices[mk]] == p) pr.markers.push_back(spec_in.names[mk]);
  }
  rep.translation_loo_percent = 100.0 * model.regression.group_loo_rms()[k] / diagonal;
  {
    size_t g = k + 1;
    for (int p = 0; p < k; ++p)
      if (model.parts[p].num_modes() > 0 && g < model.regression.group_loo_rms().size())
        rep.parts[p].shape_loo = model.regression.group_loo_rms()[g++];
  }
  rep.reference = Join(model.spec, {model.graph.reference.first, model.graph.reference.second});
  for (const auto& limb : model.graph.limbs) rep.limbs.push_back(Join(model.spec, limb));
  rep.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (report) *report = rep;
  ReportProgress(progress, 1.0, "done");
  return model;
}

Model TrainModel(const TrainOptions& options, const MeshSequence& mesh,
                 const MarkerTrajectories& markers, const MarkerSpec& spec, TrainReport* report,
                 const ProgressCallback& progress) {
  ValidateMeshSequence(mesh, "mesh sequence");
  CheckMarkerSpec(spec, mesh.num_vertices(), "marker spec");
  const std::vector<int> columns = MatchSpecMarkers(spec, markers, "markers");
  std::vector<Eigen::Matrix3Xd> frames(markers.num_frames());
  for (int j = 0; j < markers.num_frames(); ++j) {
    frames[j].resize(3, spec.num_markers());
    for (int k = 0; k < spec.num_markers(); ++k) frames[j].col(k) = markers.position(j, columns[k]);
  }
  for (int k = 0; k < spec.num_markers(); ++k)
    if (markers.CountValid(columns[k]) == 0)
      ThrowInputError("markers", "marker '" + spec.names[k] + "'", "no valid value in any frame");
  return TrainModelFromFrames(options, mesh.topology, mesh.RestOrFirstFrame(), mesh.frames, frames,
                              spec, report, progress);
}

void Model::Finalize() {
  const auto neighbors = VertexNeighbors(topology, num_vertices);
  std::vector<std::vector<int>> sets;
  for (const auto& p : parts) sets.push_back(p.vertices);
  if (blend_weights.size() != parts.size()) blend_weights = ComputeBlendWeights(sets, neighbors, num_vertices);
  synthesizer_ = Synthesizer(parts, adjacent_pairs, overlaps, skeleton.parent, skeleton.order,
                             blend_weights, num_vertices, max_constraints_per_overlap);
  diagonal_ = BoundingBoxDiagonal(rest);
}

double Model::MarkerWeight(const SynthesisOptions& solver, double sigma) const {
  if (sigma < 0) sigma = marker_noise;
  if (!(sigma > 0) || !(diagonal_ > 0)) return solver.marker_weight;
  if (!(solver.marker_weight > 0)) return 0.0;
  const double relative = sigma / diagonal_;
  return 1.0 / (1.0 / solver.marker_weight + relative * relative / noisy_marker_weight);
}

Eigen::Matrix3Xd Model::SynthesizeFrame(const SynthesisOptions& solver, bool use_marker_positions,
                                        const Eigen::Matrix3Xd& markers,
                                        const Eigen::Matrix3Xd* next, SynthesisState* state,
                                        double marker_noise_sigma) const {
  const int k = num_parts();
  // Noisy markers: the features (and the body frame) come from the markers pulled towards the
  // training configurations; the positional constraints below use the markers as given.
  const double sigma = marker_noise_sigma < 0 ? marker_noise : marker_noise_sigma;
  Eigen::Matrix3Xd denoised;
  Rigid3 observed_body;
  if (sigma > 0 && !marker_prior.empty() && marker_prior_options.neighbours > 0 &&
      markers.allFinite() && ComputeBodyFrame(markers, graph, up, &observed_body)) {
    const Eigen::Matrix3d r = observed_body.rotation.toRotationMatrix();
    const Eigen::Matrix3Xd local = r.transpose() * (markers.colwise() - observed_body.translation);
    denoised = (r * marker_prior.Denoise(marker_prior_options, local, sigma)).colwise() +
               observed_body.translation;
  }
  const Eigen::Matrix3Xd& feature_markers = denoised.size() > 0 ? denoised : markers;
  Eigen::VectorXd x = PoseFeatureRow(features, graph, up, feature_markers, next, false);
  x = adaption.Apply(x);
  const Eigen::VectorXd y = regression.Predict(x);
  Rigid3 body;
  if (!ComputeBodyFrame(feature_markers, graph, up, &body))
    ThrowInputError("markers", "", "cannot form the body frame from the reference markers");
  SynthesisInput input;
  input.rotations.resize(k);
  input.shapes.resize(k);
  for (int p = 0; p < k; ++p)
    input.rotations[p] = body.rotation * RotationExp(y.segment<3>(3 * p)) * mean_body_rotations[p];
  input.root_translation = body.translation + body.rotation * Eigen::Vector3d(y.segment<3>(3 * k));
  int col = 3 * k + 3;
  for (int p = 0; p < k; ++p) {
    const int km = parts[p].num_modes();
    input.shapes[p] = BoundedShapeCoefficients(y.segment(col, km), parts[p].variances);
    col += km;
  }
  if (use_marker_positions)
    for (int mk = 0; mk < spec.num_markers(); ++mk)
      input.markers.emplace_back(spec.vertices[mk], markers.col(mk));
  if (solver.rotation_confidence_power > 0 &&
      static_cast<int>(regression.group_loo_rms().size()) >= k) {
    double log_sum = 0.0;
    for (int p = 0; p < k; ++p) log_sum += std::log(std::max(regression.group_loo_rms()[p], 1e-12));
    const double g = std::exp(log_sum / k);
    input.rotation_confidence.resize(k);
    for (int p = 0; p < k; ++p)
      input.rotation_confidence[p] = std::pow(g / std::max(regression.group_loo_rms()[p], 1e-12),
                                              2.0 * solver.rotation_confidence_power);
  }
  SynthesisState local;
  SynthesisState* s = state ? state : &local;
  SynthesisOptions weighted = solver;
  weighted.marker_weight = MarkerWeight(solver, marker_noise_sigma);
  if (sigma > 0) weighted.register_to_markers = true;
  synthesizer_.Solve(weighted, input, s);
  Eigen::Matrix3Xd out;
  synthesizer_.Assemble(*s, &out);
  return out;
}

MeshSequence Model::Synthesize(const SynthesizeOptions& options, const MarkerTrajectories& markers,
                               SynthesizeReport* report, const ProgressCallback& progress) const {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<int> columns = MatchSpecMarkers(spec, markers, "markers");
  const int m = spec.num_markers(), fcount = markers.num_frames();
  if (fcount < 1) ThrowInputError("markers", "", "no marker frames");
  if (!(options.marker_scale > 0) || !std::isfinite(options.marker_scale))
    ThrowInputError("synthesis options", "", "marker_scale must be positive");
  if (std::isnan(options.marker_noise) || std::isinf(options.marker_noise))
    ThrowInputError("synthesis options", "", "marker_noise must be finite (< 0 = as trained)");
  const SynthesisOptions& solver = options.use_model_solver ? synthesis : options.solver;
  const std::string why = solver.Check();
  if (!why.empty()) ThrowInputError("synthesis options", "", why);
  SynthesizeReport rep;
  // Missing values: moved with their nearest markers (rest mesh distances), else held.
  Eigen::Matrix3Xd layout(3, m);
  for (int mk = 0; mk < m; ++mk) layout.col(mk) = rest.col(spec.vertices[mk]);
  MarkerFillReport fill;
  std::vector<Eigen::Matrix3Xd> frames =
      FillMissingMarkers(markers, columns, spec.names, layout, MarkerFillOptions(), &fill);
  for (Eigen::Matrix3Xd& frame : frames)
    for (int mk = 0; mk < m; ++mk)
      frame.col(mk) = options.mesh_from_markers * Eigen::Vector3d(options.marker_scale * frame.col(mk));
  rep.filled_values = fill.moved + fill.held;
  rep.filled_by_neighbours = fill.moved;
  rep.frames_with_filled_markers = fill.frames;
  const bool use_positions = options.use_marker_positions < 0 ? markers_in_mesh_space
                                                             : options.use_marker_positions > 0;
  MeshSequence out;
  out.topology = topology;
  out.rate_hz = markers.rate_hz() > 0 ? markers.rate_hz() : 0.0;
  out.rest = rest;
  out.frames.resize(fcount);
  SynthesisState state;
  for (int f = 0; f < fcount; ++f) {
    const Eigen::Matrix3Xd* next = f + 1 < fcount ? &frames[f + 1] : nullptr;
    try {
      out.frames[f] =
          SynthesizeFrame(solver, use_positions, frames[f], next, &state, options.marker_noise);
    } catch (const InputError& e) {
      ThrowInputError("markers", AtFrame(f + 1), e.what());
    }
    if (progress && (f % 16 == 0 || f + 1 == fcount)) progress((f + 1.0) / fcount, "synthesis");
  }
  rep.num_frames = fcount;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  rep.ms_per_frame = 1000.0 * rep.seconds / fcount;
  if (report) *report = rep;
  return out;
}

std::string TrainReport::Format() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(3);
  s << "mesh: " << num_vertices << " vertices, " << num_mesh_frames << " frames; markers: "
    << num_marker_frames << " frames; training pairs: " << num_training_pairs << "\n";
  s << "segmentation: " << segmentation.num_parts << " parts, rigid residual "
    << segmentation.rigid_rms_percent << " % of d (per coordinate), " << segmentation.time_s
    << " s\n";
  s << "marker noise: " << marker_noise << " mesh units per coordinate ("
    << (diagonal > 0 ? 100.0 * marker_noise / diagonal : 0.0) << " % of d"
    << (marker_noise_estimated ? ", estimated" : "") << ")\n";
  if (marker_noise > 0) {
    s << "marker prior: ";
    if (marker_prior_neighbours > 0 && marker_prior_frames >= 2)
      s << marker_prior_neighbours << " nearest of " << marker_prior_frames
        << " training frames denoise the driving markers' features\n";
    else
      s << "off\n";
  }
  s << "marker graph" << (graph_derived ? " (derived from the skeleton)" : "") << ": reference "
    << reference << "\n";
  for (const auto& l : limbs) s << "  limb " << l << "\n";
  s << "part  core  verts  parent  modes  explained  rot LOO deg  shape LOO  markers\n";
  for (size_t p = 0; p < parts.size(); ++p) {
    const PartReport& r = parts[p];
    s << (p == static_cast<size_t>(root_part) ? "*" : " ");
    s.width(3);
    s << p << "  ";
    s.width(4);
    s << r.core_vertices << "  ";
    s.width(5);
    s << r.vertices << "  ";
    s.width(6);
    s << r.parent << "  ";
    s.width(5);
    s << r.shape_modes << "  ";
    s.width(9);
    s << 100.0 * r.explained_variance << "  ";
    s.width(11);
    s << r.rotation_loo_deg << "  ";
    s.width(9);
    s << r.shape_loo << "  ";
    for (const auto& mk : r.markers) s << mk << " ";
    s << "\n";
  }
  s << "root translation LOO: " << translation_loo_percent << " % of d\n";
  if (adaption.performed)
    s << "pose adaption: " << (adaption.cyclic ? "cyclic" : "DTW") << ", phase " << adaption.phase
      << ", speed " << adaption.speed << " mesh frames per marker frame, mean cost "
      << adaption.mean_cost << "\n";
  s << "analysis time: " << time_s << " s\n";
  return s.str();
}

// ---------------------------------------------------------------- model file

namespace {

constexpr char kMagic[8] = {'M', 'S', 'H', 'S', 'T', 'E', 'E', 'R'};
// Version 2 appends the marker noise and its weight, version 3 the marker prior (its options
// and training frames); version 1 and 2 files still load (exact markers, no prior).
constexpr std::uint32_t kVersion = 3;
constexpr std::size_t kHeaderSize = 8 + 4 + 8 + 8;

std::uint64_t Fnv1a(const char* data, std::size_t size) {
  std::uint64_t h = 1469598103934665603ULL;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ULL;
  }
  return h;
}

class Writer {
 public:
  template <typename T>
  void Pod(const T& v) {
    const char* p = reinterpret_cast<const char*>(&v);
    out_.append(p, sizeof(T));
  }
  void I(std::int64_t v) { Pod(v); }
  void D(double v) { Pod(v); }
  void Str(const std::string& s) {
    I(static_cast<std::int64_t>(s.size()));
    out_ += s;
  }
  void Ints(const std::vector<int>& v) {
    I(static_cast<std::int64_t>(v.size()));
    for (int x : v) Pod(static_cast<std::int32_t>(x));
  }
  void Doubles(const std::vector<double>& v) {
    I(static_cast<std::int64_t>(v.size()));
    if (!v.empty()) out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
  }
  void Mat(const Eigen::MatrixXd& m) {
    I(m.rows());
    I(m.cols());
    if (m.size() > 0) out_.append(reinterpret_cast<const char*>(m.data()), m.size() * sizeof(double));
  }
  void Vec(const Eigen::VectorXd& v) { Mat(v); }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const char* data, std::size_t size, std::string source)
      : data_(data), size_(size), source_(std::move(source)) {}
  template <typename T>
  T Pod() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::int64_t I() { return Pod<std::int64_t>(); }
  int Count(std::size_t element_size, std::int64_t max = std::numeric_limits<int>::max()) {
    const std::int64_t c = I();
    if (c < 0 || c > max || static_cast<std::uint64_t>(c) * element_size > size_ - pos_)
      Fail("implausible count " + std::to_string(c));
    return static_cast<int>(c);
  }
  int Int() { return static_cast<int>(I()); }
  double D() { return Pod<double>(); }
  std::string Str() {
    const int n = Count(1);
    std::string s(data_ + pos_, n);
    pos_ += n;
    return s;
  }
  std::vector<int> Ints() {
    const int n = Count(4);
    std::vector<int> v(n);
    for (int i = 0; i < n; ++i) v[i] = Pod<std::int32_t>();
    return v;
  }
  std::vector<double> Doubles() {
    const int n = Count(8);
    std::vector<double> v(n);
    if (n > 0) std::memcpy(v.data(), data_ + pos_, n * sizeof(double));  // empty: data() may be null
    pos_ += n * sizeof(double);
    return v;
  }
  Eigen::MatrixXd Mat() {
    const std::int64_t r = I(), c = I();
    if (r < 0 || c < 0 || (r > 0 && static_cast<std::uint64_t>(c) > (size_ - pos_) / 8 / r))
      Fail("implausible matrix size " + std::to_string(r) + " x " + std::to_string(c));
    Eigen::MatrixXd m(r, c);
    if (m.size() > 0) std::memcpy(m.data(), data_ + pos_, m.size() * sizeof(double));
    pos_ += m.size() * sizeof(double);
    return m;
  }
  Eigen::VectorXd Vec() {
    Eigen::MatrixXd m = Mat();
    if (m.cols() != 1 && m.size() != 0) Fail("expected a vector");
    return Eigen::Map<Eigen::VectorXd>(m.data(), m.size());
  }
  [[noreturn]] void Fail(const std::string& what) const {
    ThrowInputError(source_, AtByte(kHeaderSize + pos_), "corrupt model file: " + what);
  }
  bool done() const { return pos_ == size_; }

 private:
  void Need(std::size_t n) {
    if (n > size_ - pos_) Fail("truncated");
  }
  const char* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  std::string source_;
};

void WriteSynthesisOptions(Writer& w, const SynthesisOptions& o) {
  w.I(o.iterations);
  w.I(o.greedy_kabsch);
  w.I(o.optimize_shape);
  w.D(o.overlap_weight);
  w.D(o.marker_weight);
  w.D(o.rotation_weight);
  w.D(o.translation_weight);
  w.D(o.beta);
}

SynthesisOptions ReadSynthesisOptions(Reader& r) {
  SynthesisOptions o;
  o.iterations = r.Int();
  o.greedy_kabsch = r.I() != 0;
  o.optimize_shape = r.I() != 0;
  o.overlap_weight = r.D();
  o.marker_weight = r.D();
  o.rotation_weight = r.D();
  o.translation_weight = r.D();
  o.beta = r.D();
  return o;
}

}  // namespace

std::string SerializeModel(const Model& m) {
  Writer w;
  w.I(m.num_vertices);
  w.Ints(m.topology.face_offsets);
  w.Ints(m.topology.face_vertices);
  w.Mat(m.rest);
  w.I(m.spec.num_markers());
  for (int k = 0; k < m.spec.num_markers(); ++k) w.Str(m.spec.names[k]);
  w.Ints(m.spec.vertices);
  w.I(m.graph.reference.first);
  w.I(m.graph.reference.second);
  w.I(static_cast<std::int64_t>(m.graph.limbs.size()));
  for (const auto& l : m.graph.limbs) w.Ints(l);
  w.I(m.markers_in_mesh_space);
  w.D(m.up.x());
  w.D(m.up.y());
  w.D(m.up.z());
  w.I(m.features.positions);
  w.I(m.features.lengths);
  w.I(m.features.angles);
  w.I(m.features.directions);
  w.Ints(m.labels);
  w.I(static_cast<std::int64_t>(m.adjacent_pairs.size()));
  for (size_t e = 0; e < m.adjacent_pairs.size(); ++e) {
    w.I(m.adjacent_pairs[e].first);
    w.I(m.adjacent_pairs[e].second);
    w.Ints(m.overlaps[e]);
  }
  w.I(m.skeleton.root);
  w.Ints(m.skeleton.parent);
  w.Ints(m.skeleton.order);
  w.Ints(m.skeleton.parent_pair);
  w.Mat(m.skeleton.joints_rest);
  w.Doubles(m.skeleton.joint_rms);
  w.I(m.num_parts());
  for (const auto& p : m.parts) {
    w.Ints(p.vertices);
    w.Vec(p.mean);
    w.Mat(p.modes);
    w.Vec(p.variances);
    w.D(p.explained);
    w.D(p.rest_origin.x());
    w.D(p.rest_origin.y());
    w.D(p.rest_origin.z());
  }
  for (const auto& b : m.blend_weights) w.Doubles(b);
  for (const auto& q : m.mean_body_rotations) {
    w.D(q.w());
    w.D(q.x());
    w.D(q.y());
    w.D(q.z());
  }
  const RidgeRegression& reg = m.regression;
  w.Vec(reg.x_mean_);
  w.Vec(reg.x_scale_);
  w.Vec(reg.y_mean_);
  w.Mat(reg.weights_);
  w.I(static_cast<std::int64_t>(reg.groups_.size()));
  for (size_t g = 0; g < reg.groups_.size(); ++g) {
    w.I(reg.groups_[g].begin);
    w.I(reg.groups_[g].size);
    w.D(reg.group_lambdas_[g]);
    w.D(reg.group_loo_rms_[g]);
    w.I(reg.group_at_edge_[g]);
  }
  w.Vec(m.adaption.scale);
  w.Vec(m.adaption.offset);
  WriteSynthesisOptions(w, m.synthesis);
  w.I(m.max_constraints_per_overlap);
  w.D(m.marker_noise);
  w.D(m.noisy_marker_weight);
  w.I(m.synthesis.register_to_markers);
  w.D(m.synthesis.rotation_confidence_power);
  w.I(m.features.template_body_frame);
  w.Mat(m.graph.body_template);
  w.Vec(m.graph.body_weights);
  w.I(m.marker_prior_options.neighbours);
  w.D(m.marker_prior_options.floor);
  w.D(m.marker_prior.training_sigma_);
  w.I(static_cast<std::int64_t>(m.marker_prior.frames_.size()));
  for (const auto& f : m.marker_prior.frames_) w.Mat(f);
  std::string& payload = w.bytes();
  std::string out(kMagic, 8);
  const std::uint32_t version = kVersion;
  out.append(reinterpret_cast<const char*>(&version), 4);
  const std::uint64_t size = payload.size(), sum = Fnv1a(payload.data(), payload.size());
  out.append(reinterpret_cast<const char*>(&size), 8);
  out.append(reinterpret_cast<const char*>(&sum), 8);
  out += payload;
  return out;
}

Model DeserializeModel(const std::string& bytes, const std::string& source) {
  if (bytes.size() < kHeaderSize || std::memcmp(bytes.data(), kMagic, 8) != 0)
    ThrowInputError(source, "", "not a meshsteer model file (bad magic)");
  std::uint32_t version;
  std::uint64_t size, sum;
  std::memcpy(&version, bytes.data() + 8, 4);
  std::memcpy(&size, bytes.data() + 12, 8);
  std::memcpy(&sum, bytes.data() + 20, 8);
  if (version < 1 || version > kVersion)
    ThrowInputError(source, "", "model file version " + std::to_string(version) +
                                    " is not supported (this build reads versions 1 to " +
                                    std::to_string(kVersion) + ")");
  if (size != bytes.size() - kHeaderSize)
    ThrowInputError(source, "", "model file size mismatch: header says " + std::to_string(size) +
                                    " payload bytes, found " +
                                    std::to_string(bytes.size() - kHeaderSize) + " (truncated?)");
  if (Fnv1a(bytes.data() + kHeaderSize, size) != sum)
    ThrowInputError(source, "", "model file checksum mismatch (corrupt file)");
  Reader r(bytes.data() + kHeaderSize, size, source);
  Model m;
  m.num_vertices = r.Int();
  m.topology.face_offsets = r.Ints();
  m.topology.face_vertices = r.Ints();
  m.rest = r.Mat();
  const int nm = r.Count(8, 1 << 20);
  for (int k = 0; k < nm; ++k) m.spec.names.push_back(r.Str());
  m.spec.vertices = r.Ints();
  m.graph.reference.first = r.Int();
  m.graph.reference.second = r.Int();
  const int nl = r.Count(8, 1 << 20);
  for (int l = 0; l < nl; ++l) m.graph.limbs.push_back(r.Ints());
  m.spec.reference = m.graph.reference;
  m.spec.limbs = m.graph.limbs;
  m.markers_in_mesh_space = r.I() != 0;
  m.up.x() = r.D();
  m.up.y() = r.D();
  m.up.z() = r.D();
  m.features.positions = r.I() != 0;
  m.features.lengths = r.I() != 0;
  m.features.angles = r.I() != 0;
  m.features.directions = r.I() != 0;
  m.labels = r.Ints();
  const int np = r.Count(16, 1 << 24);
  for (int e = 0; e < np; ++e) {
    const int a = r.Int(), b = r.Int();
    m.adjacent_pairs.emplace_back(a, b);
    m.overlaps.push_back(r.Ints());
  }
  m.skeleton.root = r.Int();
  m.skeleton.parent = r.Ints();
  m.skeleton.order = r.Ints();
  m.skeleton.parent_pair = r.Ints();
  m.skeleton.joints_rest = r.Mat();
  m.skeleton.joint_rms = r.Doubles();
  const int k = r.Count(8, 1 << 20);
  m.parts.resize(k);
  for (auto& p : m.parts) {
    p.vertices = r.Ints();
    p.mean = r.Vec();
    p.modes = r.Mat();
    p.variances = r.Vec();
    p.explained = r.D();
    p.rest_origin.x() = r.D();
    p.rest_origin.y() = r.D();
    p.rest_origin.z() = r.D();
  }
  m.blend_weights.resize(k);
  for (auto& b : m.blend_weights) b = r.Doubles();
  m.mean_body_rotations.resize(k);
  for (auto& q : m.mean_body_rotations) {
    const double w = r.D(), x = r.D(), y = r.D(), z = r.D();
    q = Eigen::Quaterniond(w, x, y, z);
  }
  RidgeRegression& reg = m.regression;
  reg.x_mean_ = r.Vec();
  reg.x_scale_ = r.Vec();
  reg.y_mean_ = r.Vec();
  reg.weights_ = r.Mat();
  const int ng = r.Count(8, 1 << 24);
  for (int g = 0; g < ng; ++g) {
    RidgeGroup group;
    group.begin = r.Int();
    group.size = r.Int();
    reg.groups_.push_back(group);
    reg.group_lambdas_.push_back(r.D());
    reg.group_loo_rms_.push_back(r.D());
    reg.group_at_edge_.push_back(r.I() != 0);
  }
  m.adaption.scale = r.Vec();
  m.adaption.offset = r.Vec();
  m.synthesis = ReadSynthesisOptions(r);
  m.max_constraints_per_overlap = r.Int();
  if (version >= 2) {
    m.marker_noise = r.D();
    m.noisy_marker_weight = r.D();
    m.synthesis.register_to_markers = r.I() != 0;
    m.synthesis.rotation_confidence_power = r.D();
    m.features.template_body_frame = r.I() != 0;
    const Eigen::MatrixXd body_template = r.Mat();
    if (body_template.size() > 0 && body_template.rows() != 3) r.Fail("body template rows");
    if (body_template.size() > 0) m.graph.body_template = body_template;
    m.graph.body_weights = r.Vec();
  }
  if (version >= 3) {
    m.marker_prior_options.neighbours = r.Int();
    m.marker_prior_options.floor = r.D();
    const double training_sigma = r.D();
    const int count = r.Count(8, 1 << 24);
    std::vector<Eigen::Matrix3Xd> frames;
    for (int f = 0; f < count; ++f) {
      const Eigen::MatrixXd frame = r.Mat();
      if (frame.rows() != 3 || frame.cols() != nm) r.Fail("marker prior frame size");
      frames.push_back(frame);
    }
    try {
      m.marker_prior.Fit(std::move(frames), training_sigma);  // its checks: finite values
    } catch (const InputError&) {
      ThrowInputError(source, "", "inconsistent model file: marker prior");
    }
  } else {
    m.marker_prior_options.neighbours = 0;  // models before version 3 have no prior
  }
  if (!r.done()) r.Fail("trailing bytes");
  // Consistency checks (sizes and index ranges), so a crafted file cannot crash synthesis.
  const int n = m.num_vertices;
  auto fail = [&](const std::string& what) { ThrowInputError(source, "", "inconsistent model file: " + what); };
  if (n < 1 || m.rest.rows() != 3 || m.rest.cols() != n) fail("rest mesh size");
  try {
    ValidateTopology(m.topology, n, source, "");
  } catch (const InputError&) {
    fail("faces");
  }
  if (static_cast<int>(m.spec.vertices.size()) != nm) fail("marker count");
  for (int v : m.spec.vertices)
    if (v < 0 || v >= n) fail("marker vertex out of range");
  auto check_marker = [&](int i) { if (i < 0 || i >= nm) fail("marker index out of range"); };
  check_marker(m.graph.reference.first);
  check_marker(m.graph.reference.second);
  for (const auto& l : m.graph.limbs) {
    if (l.size() < 2) fail("limb too short");
    for (int i : l) check_marker(i);
  }
  if (static_cast<int>(m.labels.size()) != n) fail("label count");
  for (int l : m.labels)
    if (l < 0 || l >= k) fail("label out of range");
  for (size_t e = 0; e < m.adjacent_pairs.size(); ++e) {
    const auto [a, b] = m.adjacent_pairs[e];
    if (a < 0 || b < 0 || a >= k || b >= k || a >= b) fail("adjacent pair");
    for (int v : m.overlaps[e])
      if (v < 0 || v >= n) fail("overlap vertex");
  }
  if (static_cast<int>(m.skeleton.parent.size()) != k || static_cast<int>(m.skeleton.order.size()) != k ||
      static_cast<int>(m.skeleton.parent_pair.size()) != k || m.skeleton.root < 0 || m.skeleton.root >= k)
    fail("skeleton size");
  for (int p = 0; p < k; ++p) {
    if (m.skeleton.parent[p] < -1 || m.skeleton.parent[p] >= k) fail("skeleton parent");
    if (m.skeleton.order[p] < 0 || m.skeleton.order[p] >= k) fail("skeleton order");
    if (m.skeleton.parent_pair[p] < -1 || m.skeleton.parent_pair[p] >= np) fail("skeleton edge");
  }
  std::vector<char> covered(n, 0);
  int num_out = 3 * k + 3;
  for (int p = 0; p < k; ++p) {
    const auto& part = m.parts[p];
    const int pn = part.num_vertices();
    if (pn < 1 || part.mean.size() != 3 * pn || part.modes.rows() != 3 * pn ||
        part.variances.size() != part.modes.cols() || m.blend_weights[p].size() != static_cast<size_t>(pn))
      fail("part " + std::to_string(p) + " sizes");
    for (int i = 0; i < pn; ++i) {
      const int v = part.vertices[i];
      if (v < 0 || v >= n || (i > 0 && v <= part.vertices[i - 1])) fail("part vertex list");
      covered[v] = 1;
    }
    num_out += part.num_modes();
  }
  for (int v = 0; v < n; ++v)
    if (!covered[v]) fail("vertex " + std::to_string(v) + " in no part");
  const int nf = reg.x_mean_.size();
  if (reg.x_scale_.size() != nf || reg.weights_.rows() != nf || reg.y_mean_.size() != num_out ||
      reg.weights_.cols() != num_out)
    fail("regression sizes");
  Model probe;
  if (nf != NumPoseFeatures(m.features, m.graph, nm)) fail("feature count");
  if (!m.adaption.empty() && (m.adaption.scale.size() != nf || m.adaption.offset.size() != nf))
    fail("adaption size");
  if (!m.synthesis.Check().empty() || m.max_constraints_per_overlap < 1) fail("synthesis options");
  if (!(m.marker_noise >= 0) || !std::isfinite(m.marker_noise) || !(m.noisy_marker_weight > 0) ||
      !std::isfinite(m.noisy_marker_weight))
    fail("marker noise");
  if (m.graph.body_template.size() > 0 &&
      (m.graph.body_template.rows() != 3 || m.graph.body_template.cols() != nm ||
       m.graph.body_weights.size() != nm || !m.graph.body_template.allFinite() ||
       !m.graph.body_weights.allFinite()))
    fail("body template");
  if (!m.marker_prior_options.Check().empty()) fail("marker prior options");
  m.Finalize();
  return m;
}

void SaveModel(const std::string& path, const Model& model) {
  const std::string bytes = SerializeModel(model);
  AtomicOutputFile out(path);
  out.stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.Commit();
}

Model LoadModel(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError(path, "", "cannot open the model file");
  std::ostringstream s;
  s << in.rdbuf();
  return DeserializeModel(s.str(), path);
}

}  // namespace meshsteer
