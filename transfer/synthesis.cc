#include "transfer/synthesis.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <sstream>

#include <Eigen/Cholesky>

#include "core/error.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {

std::string SynthesisOptions::Check() const {
  std::ostringstream why;
  if (iterations < 0) why << "iterations must be >= 0; ";
  auto nonneg = [&](double v, const char* name) {
    if (!(v >= 0) || !std::isfinite(v)) why << name << " must be finite and >= 0; ";
  };
  nonneg(overlap_weight, "overlap_weight");
  nonneg(marker_weight, "marker_weight");
  nonneg(rotation_weight, "rotation_weight");
  nonneg(translation_weight, "translation_weight");
  nonneg(beta, "beta");
  nonneg(rotation_confidence_power, "rotation_confidence_power");
  return why.str();
}

std::vector<std::vector<double>> ComputeBlendWeights(const std::vector<std::vector<int>>& parts,
                                                     const std::vector<std::vector<int>>& neighbors,
                                                     int n) {
  const int k = static_cast<int>(parts.size());
  std::vector<std::vector<double>> raw(k);
  std::vector<double> total(n, 0.0);
  std::vector<int> local(n, -1), depth(n, 0);
  for (int p = 0; p < k; ++p) {
    const auto& verts = parts[p];
    for (size_t i = 0; i < verts.size(); ++i) local[verts[i]] = static_cast<int>(i);
    std::deque<int> queue;
    std::vector<int> d(verts.size(), 0);
    for (size_t i = 0; i < verts.size(); ++i) {
      bool boundary = false;
      for (int u : neighbors[verts[i]]) boundary |= local[u] < 0;
      if (boundary) {
        d[i] = 1;
        queue.push_back(static_cast<int>(i));
      }
    }
    while (!queue.empty()) {
      const int i = queue.front();
      queue.pop_front();
      for (int u : neighbors[verts[i]]) {
        const int j = local[u];
        if (j >= 0 && d[j] == 0) {
          d[j] = d[i] + 1;
          queue.push_back(j);
        }
      }
    }
    raw[p].resize(verts.size());
    for (size_t i = 0; i < verts.size(); ++i) {
      // A part that covers a whole component has no boundary: depth 0 means "deep inside".
      const double w = d[i] == 0 ? 1e3 : d[i] - 0.5;
      raw[p][i] = w;
      total[verts[i]] += w;
    }
    for (int v : verts) local[v] = -1;
  }
  for (int p = 0; p < k; ++p)
    for (size_t i = 0; i < parts[p].size(); ++i) raw[p][i] /= total[parts[p][i]];
  return raw;
}

Synthesizer::Synthesizer(std::vector<PartShapeModel> models_in,
                         const std::vector<std::pair<int, int>>& pairs,
                         const std::vector<std::vector<int>>& overlaps,
                         const std::vector<int>& parent, const std::vector<int>& order,
                         const std::vector<std::vector<double>>& blend_weights, int num_vertices,
                         int max_constraints)
    : models_(std::move(models_in)), parent_(parent), order_(order), blend_(blend_weights),
      num_vertices_(num_vertices) {
  const int k = static_cast<int>(models_.size());
  MESHSTEER_CHECK(static_cast<int>(parent.size()) == k && static_cast<int>(blend_.size()) == k);
  const std::vector<PartShapeModel>* models = &models_;
  parent_pair_.assign(k, -1);
  for (size_t e = 0; e < pairs.size(); ++e) {
    Pair pair;
    pair.a = pairs[e].first;
    pair.b = pairs[e].second;
    const auto& shared = overlaps[e];
    const int count = static_cast<int>(shared.size());
    const int take = max_constraints > 0 ? std::min(count, max_constraints) : count;
    for (int s = 0; s < take; ++s) {
      const int v = shared[static_cast<size_t>(static_cast<long long>(s) * count / take)];
      const int la = LocalIndex(pair.a, v), lb = LocalIndex(pair.b, v);
      if (la < 0 || lb < 0) continue;
      pair.local_a.push_back(la);
      pair.local_b.push_back(lb);
    }
    if (pair.local_a.empty()) continue;
    const int idx = static_cast<int>(pairs_.size());
    if (parent_[pair.b] == pair.a) parent_pair_[pair.b] = idx;
    if (parent_[pair.a] == pair.b) parent_pair_[pair.a] = idx;
    pairs_.push_back(std::move(pair));
  }
  radius2_.resize(k);
  for (int p = 0; p < k; ++p) {
    const auto& m = (*models)[p];
    radius2_[p] = m.mean.squaredNorm() / std::max(1, m.num_vertices());
  }
}

int Synthesizer::LocalIndex(int part, int vertex) const {
  const auto& verts = models_[part].vertices;
  const auto it = std::lower_bound(verts.begin(), verts.end(), vertex);
  if (it == verts.end() || *it != vertex) return -1;
  return static_cast<int>(it - verts.begin());
}

namespace {

inline Eigen::Matrix3d Hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Part-local point of local vertex i for coefficients c.
inline Eigen::Vector3d LocalPoint(const PartShapeModel& m, int i, const Eigen::VectorXd& c) {
  Eigen::Vector3d x = m.mean.segment<3>(3 * i);
  if (c.size() > 0) x.noalias() += m.modes.middleRows<3>(3 * i) * c;
  return x;
}

}  // namespace

void Synthesizer::Solve(const SynthesisOptions& options, const SynthesisInput& input,
                        SynthesisState* state, SynthesisReport* report) const {
  const int k = num_parts();
  const auto& models = models_;
  MESHSTEER_CHECK(static_cast<int>(input.rotations.size()) == k);
  MESHSTEER_CHECK(static_cast<int>(input.shapes.size()) == k);
  state->rotations.resize(k);
  state->translations.resize(k);
  state->shapes.resize(k);
  std::vector<double> rot_conf(k, 1.0);
  if (!input.rotation_confidence.empty()) rot_conf = input.rotation_confidence;
  // --- Greedy alignment ---
  for (int p = 0; p < k; ++p) {
    state->rotations[p] = input.rotations[p].normalized().toRotationMatrix();
    state->shapes[p] = input.shapes[p];
    state->translations[p].setZero();
  }
  // Marker constraints as (part, local index, weight, target).
  struct MarkerTerm {
    int part, local;
    double weight;
    Eigen::Vector3d target;
  };
  std::vector<MarkerTerm> markers;
  for (const auto& [vertex, target] : input.markers) {
    if (!target.allFinite()) continue;
    for (int p = 0; p < k; ++p) {
      const int l = LocalIndex(p, vertex);
      if (l >= 0 && blend_[p][l] > 0)
        markers.push_back({p, l, options.marker_weight * blend_[p][l], target});
    }
  }
  for (int p : order_) {
    if (parent_[p] < 0 || parent_pair_[p] < 0) {
      state->translations[p] = input.root_translation;
      continue;
    }
    const Pair& pair = pairs_[parent_pair_[p]];
    const bool p_is_a = pair.a == p;
    const int q = parent_[p];
    const auto& lp = p_is_a ? pair.local_a : pair.local_b;
    const auto& lq = p_is_a ? pair.local_b : pair.local_a;
    RigidFitAccumulator acc;
    Eigen::Vector3d mean_target = Eigen::Vector3d::Zero(), mean_source = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < lp.size(); ++i) {
      const Eigen::Vector3d target = state->rotations[q] * LocalPoint(models[q], lq[i], state->shapes[q]) +
                                     state->translations[q];
      const Eigen::Vector3d source = LocalPoint(models[p], lp[i], state->shapes[p]);
      acc.Add(source, target);
      mean_target += target;
      mean_source += source;
    }
    if (options.greedy_kabsch && lp.size() >= 3) {
      const Rigid3 t = acc.Solve();
      state->rotations[p] = t.rotation.toRotationMatrix();
      state->translations[p] = t.translation;
    } else {
      const double inv = 1.0 / static_cast<double>(lp.size());
      state->translations[p] = mean_target * inv - state->rotations[p] * (mean_source * inv);
    }
  }
  // --- Rigid registration of the whole body to the markers ---
  std::vector<Eigen::Quaterniond> prior_rotations(input.rotations.begin(), input.rotations.end());
  Eigen::Vector3d prior_root_translation = input.root_translation;
  if (options.register_to_markers && markers.size() >= 3) {
    RigidFitAccumulator acc;
    for (const MarkerTerm& m : markers) {
      const Eigen::Vector3d y = state->rotations[m.part] *
                                    LocalPoint(models[m.part], m.local, state->shapes[m.part]) +
                                state->translations[m.part];
      acc.Add(y, m.target, m.weight);
    }
    const Rigid3 fit = acc.Solve();
    const Eigen::Matrix3d r = fit.rotation.toRotationMatrix();
    for (int p = 0; p < k; ++p) {
      state->rotations[p] = r * state->rotations[p];
      state->translations[p] = fit * state->translations[p];
      prior_rotations[p] = (fit.rotation * prior_rotations[p]).normalized();
    }
    prior_root_translation = fit * prior_root_translation;
  }
  // --- Joint Gauss-Newton refinement ---
  std::vector<int> offset(k + 1, 0);
  for (int p = 0; p < k; ++p)
    offset[p + 1] = offset[p] + 6 + (options.optimize_shape ? models[p].num_modes() : 0);
  const int dim = offset[k];
  Eigen::MatrixXd h(dim, dim);
  Eigen::VectorXd g(dim);
  std::vector<Eigen::MatrixXd> jac(k);  // 3 x (6 + k_p) per part, reused
  for (int p = 0; p < k; ++p) jac[p].resize(3, offset[p + 1] - offset[p]);
  const int root = order_.empty() ? 0 : order_[0];
  auto jacobian = [&](int p, int local, Eigen::Vector3d* y) {
    const Eigen::Vector3d x = LocalPoint(models[p], local, state->shapes[p]);
    const Eigen::Vector3d rx = state->rotations[p] * x;
    *y = rx + state->translations[p];
    Eigen::MatrixXd& j = jac[p];
    j.leftCols<3>() = -Hat(rx);
    j.middleCols<3>(3).setIdentity();
    if (j.cols() > 6) j.rightCols(j.cols() - 6).noalias() = state->rotations[p] * models[p].modes.middleRows<3>(3 * local);
  };
  auto cost_and_system = [&](bool build) {
    double cost = 0.0;
    if (build) {
      h.setZero();
      g.setZero();
    }
    Eigen::Vector3d ya, yb;
    for (const Pair& pair : pairs_) {
      const int a = pair.a, b = pair.b;
      const int da = offset[a + 1] - offset[a], db = offset[b + 1] - offset[b];
      const double w = options.overlap_weight;
      if (w == 0) continue;
      for (size_t i = 0; i < pair.local_a.size(); ++i) {
        jacobian(a, pair.local_a[i], &ya);
        jacobian(b, pair.local_b[i], &yb);
        const Eigen::Vector3d r = ya - yb;
        cost += w * r.squaredNorm();
        if (!build) continue;
        h.block(offset[a], offset[a], da, da).noalias() += w * jac[a].transpose() * jac[a];
        h.block(offset[b], offset[b], db, db).noalias() += w * jac[b].transpose() * jac[b];
        h.block(offset[a], offset[b], da, db).noalias() -= w * jac[a].transpose() * jac[b];
        g.segment(offset[a], da).noalias() += w * jac[a].transpose() * r;
        g.segment(offset[b], db).noalias() -= w * jac[b].transpose() * r;
      }
    }
    for (const MarkerTerm& m : markers) {
      const int p = m.part, dp = offset[p + 1] - offset[p];
      jacobian(p, m.local, &ya);
      const Eigen::Vector3d r = ya - m.target;
      cost += m.weight * r.squaredNorm();
      if (!build) continue;
      h.block(offset[p], offset[p], dp, dp).noalias() += m.weight * jac[p].transpose() * jac[p];
      g.segment(offset[p], dp).noalias() += m.weight * jac[p].transpose() * r;
    }
    for (int p = 0; p < k; ++p) {
      const double w = options.rotation_weight * radius2_[p] * rot_conf[p];
      if (w > 0) {
        const Eigen::Matrix3d rel = state->rotations[p] * prior_rotations[p].toRotationMatrix().transpose();
        const Eigen::Vector3d r = RotationLog(Eigen::Quaterniond(rel));
        cost += w * r.squaredNorm();
        if (build) {
          h.block<3, 3>(offset[p], offset[p]).diagonal().array() += w;
          g.segment<3>(offset[p]) += w * r;
        }
      }
      const int km = models[p].num_modes();
      if (km > 0 && options.beta > 0) {
        const Eigen::VectorXd diff = state->shapes[p] - input.shapes[p];
        const Eigen::VectorXd inv_var = models[p].variances.cwiseMax(1e-300).cwiseInverse();
        cost += options.beta * diff.cwiseProduct(inv_var).dot(diff);
        if (build && options.optimize_shape) {
          h.block(offset[p] + 6, offset[p] + 6, km, km).diagonal() += options.beta * inv_var;
          g.segment(offset[p] + 6, km) += options.beta * diff.cwiseProduct(inv_var);
        }
      }
    }
    if (options.translation_weight > 0) {
      const Eigen::Vector3d r = state->translations[root] - prior_root_translation;
      cost += options.translation_weight * r.squaredNorm();
      if (build) {
        h.block<3, 3>(offset[root] + 3, offset[root] + 3).diagonal().array() += options.translation_weight;
        g.segment<3>(offset[root] + 3) += options.translation_weight * r;
      }
    }
    return cost;
  };
  double cost = cost_and_system(options.iterations > 0);
  const double initial = cost;
  int done = 0;
  for (int it = 0; it < options.iterations; ++it) {
    // Symmetrise (only the upper pair blocks were written) and damp lightly.
    h.triangularView<Eigen::StrictlyLower>() = h.transpose().triangularView<Eigen::StrictlyLower>();
    const double damping = 1e-9 * (h.trace() / dim + 1e-300);
    h.diagonal().array() += damping;
    const Eigen::VectorXd delta = -h.ldlt().solve(g);
    if (!delta.allFinite()) break;
    SynthesisState backup = *state;
    for (int p = 0; p < k; ++p) {
      const int o = offset[p];
      state->rotations[p] = RotationExp(delta.segment<3>(o)).toRotationMatrix() * state->rotations[p];
      state->translations[p] += delta.segment<3>(o + 3);
      const int km = offset[p + 1] - o - 6;
      if (km > 0) state->shapes[p] += delta.segment(o + 6, km);
    }
    const bool last = it + 1 == options.iterations;
    const double new_cost = cost_and_system(!last);
    ++done;
    if (!(new_cost <= cost * (1 + 1e-12))) {  // no progress: keep the previous solution
      *state = backup;
      break;
    }
    cost = new_cost;
  }
  if (report) {
    report->initial_cost = initial;
    report->final_cost = cost;
    report->iterations = done;
  }
}

void Synthesizer::Assemble(const SynthesisState& state, Eigen::Matrix3Xd* positions) const {
  positions->setZero(3, num_vertices_);
  for (int p = 0; p < num_parts(); ++p) {
    const auto& m = models_[p];
    const Eigen::Matrix3d& r = state.rotations[p];
    const Eigen::Vector3d& t = state.translations[p];
    const bool has_modes = m.num_modes() > 0;
    for (int i = 0; i < m.num_vertices(); ++i) {
      Eigen::Vector3d x = m.mean.segment<3>(3 * i);
      if (has_modes) x.noalias() += m.modes.middleRows<3>(3 * i) * state.shapes[p];
      positions->col(m.vertices[i]) += blend_[p][i] * (r * x + t);
    }
  }
}

}  // namespace meshsteer
