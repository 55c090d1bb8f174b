#include "vision/reconstruct/sequence_adjustment.h"

#include <ceres/ceres.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>

#include "core/error.h"

namespace meshsteer::reconstruct {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// How the point seen by one observation is formed from the per-frame points.
enum class MotionKind {
  kStatic,    // X_k (no tracked neighbour; only when time offsets are not refined)
  kCentral,   // X_k + (s0 + dt) (X_b - X_a) / (t_b - t_a), a = k - 1, b = k + 1
  kOneSided,  // X_k + (s0 + dt) (X_n - X_k) / (t_n - t_k), n = k - 1 or k + 1
};

// One 2D observation and its motion model. Templated evaluation, shared by the cost
// functors (automatic differentiation) and by the plain reprojection statistics.
struct Observation {
  int camera = 0;
  int frame = 0;
  int marker = 0;
  MotionKind kind = MotionKind::kStatic;
  int frame_a = -1;   // kCentral: k - 1; kOneSided: the neighbour n
  int frame_b = -1;   // kCentral: k + 1
  double s0_s = 0.0;  // observation timestamp - reference time of the frame
  double inv_span_per_s = 0.0;
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
};

struct ObservationModel {
  Camera::Params params;
  Eigen::Vector2d observed_px;
  Eigen::Vector3d centre0;
  MotionKind kind;
  double s0_s;
  double inv_span_per_s;

  // q: unit quaternion (x, y, z, w) of cam_from_world; p: the camera's centre minus camera 0's
  // (for camera 1 the baseline vector; a position is held by holding p); dt: time offset;
  // xk, xa, xb: points (xa, xb unused as the kind says).
  template <typename T>
  bool Residual(const T* q, const T* p, const T* dt, const T* xk, const T* xa, const T* xb,
                T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_vec(p);
    const Eigen::Matrix<T, 3, 1> translation = -(rotation * (centre0.cast<T>() + p_vec));
    Eigen::Matrix<T, 3, 1> x = Eigen::Map<const Eigen::Matrix<T, 3, 1>>(xk);
    if (kind != MotionKind::kStatic) {
      const T c = (T(s0_s) + dt[0]) * T(inv_span_per_s);
      const Eigen::Map<const Eigen::Matrix<T, 3, 1>> a(xa);
      if (kind == MotionKind::kCentral) {
        const Eigen::Map<const Eigen::Matrix<T, 3, 1>> b(xb);
        x += c * (b - a);
      } else {
        x += c * (a - x);
      }
    }
    const Eigen::Matrix<T, 3, 1> x_in_cam = rotation * x + translation;
    return Camera::PixelResidual(params, x_in_cam, observed_px, residual);
  }
};

struct StaticCost {
  ObservationModel model;
  template <typename T>
  bool operator()(const T* q, const T* p, const T* xk, T* residual) const {
    return model.Residual<T>(q, p, nullptr, xk, nullptr, nullptr, residual);
  }
};

struct CentralCost {
  ObservationModel model;
  template <typename T>
  bool operator()(const T* q, const T* p, const T* dt, const T* xk, const T* xa, const T* xb,
                  T* residual) const {
    return model.Residual<T>(q, p, dt, xk, xa, xb, residual);
  }
};

struct OneSidedCost {
  ObservationModel model;
  template <typename T>
  bool operator()(const T* q, const T* p, const T* dt, const T* xk, const T* xn,
                  T* residual) const {
    return model.Residual<T>(q, p, dt, xk, xn, nullptr, residual);
  }
};

// All unknowns, in the layout Ceres works on.
struct Parameters {
  std::vector<Eigen::Vector4d> q;               // per camera, (x, y, z, w)
  std::vector<Eigen::Vector3d> p;               // per camera: centre - camera 0's centre
  std::vector<double> dt;                       // per camera
  std::vector<std::vector<Eigen::Vector3d>> x;  // [frame][marker]
  std::vector<std::vector<bool>> used;          // [frame][marker]
};

Rigid3 CamFromWorld(const Parameters& prm, int c, const Eigen::Vector3d& centre0) {
  Eigen::Quaterniond r(prm.q[c][3], prm.q[c][0], prm.q[c][1], prm.q[c][2]);
  r.normalize();
  return Rigid3(r, -(r * (centre0 + prm.p[c])));
}

ObservationModel ModelOf(const CameraRig& rig, const Observation& o, const Eigen::Vector3d& c0) {
  return ObservationModel{rig.cameras[o.camera].camera.params(),
                          o.pixel_px,
                          c0,
                          o.kind,
                          o.s0_s,
                          o.inv_span_per_s};
}

// Reprojection error (px) of one observation under the parameters; infinity if behind.
double ErrorOf(const CameraRig& rig, const Observation& o, const Parameters& prm,
               const Eigen::Vector3d& c0) {
  const ObservationModel m = ModelOf(rig, o, c0);
  const double* xa = o.frame_a >= 0 ? prm.x[o.frame_a][o.marker].data() : nullptr;
  const double* xb = o.frame_b >= 0 ? prm.x[o.frame_b][o.marker].data() : nullptr;
  double r[2];
  if (!m.Residual<double>(prm.q[o.camera].data(), prm.p[o.camera].data(), &prm.dt[o.camera],
                          prm.x[o.frame][o.marker].data(), xa, xb, r))
    return std::numeric_limits<double>::infinity();
  return std::hypot(r[0], r[1]);
}

std::vector<MarkerFrame> PointsOf(const Parameters& prm, const std::vector<double>& t_ref,
                                  const std::vector<Observation>& obs, const CameraRig& rig,
                                  const Eigen::Vector3d& c0, int num_markers) {
  const int f_count = static_cast<int>(prm.x.size());
  std::vector<MarkerFrame> out(static_cast<std::size_t>(f_count));
  std::vector<std::vector<double>> sse(f_count, std::vector<double>(num_markers, 0.0));
  std::vector<std::vector<int>> count(f_count, std::vector<int>(num_markers, 0));
  for (const Observation& o : obs) {
    const double e = ErrorOf(rig, o, prm, c0);
    sse[o.frame][o.marker] += e * e;
    ++count[o.frame][o.marker];
  }
  for (int k = 0; k < f_count; ++k) {
    MarkerFrame& mf = out[k];
    mf.timestamp_s = t_ref[k];
    mf.positions_m = Eigen::Matrix3Xd::Constant(3, num_markers, kNaN);
    mf.valid.assign(num_markers, false);
    mf.quality.assign(num_markers, kNaN);
    for (int m = 0; m < num_markers; ++m) {
      if (!prm.used[k][m]) continue;
      mf.positions_m.col(m) = prm.x[k][m];
      mf.valid[m] = true;
      if (count[k][m] > 0) mf.quality[m] = std::sqrt(sse[k][m] / count[k][m]);
    }
  }
  return out;
}

double RmsOf(const std::vector<Observation>& obs, const Parameters& prm, const CameraRig& rig,
             const Eigen::Vector3d& c0) {
  double sse = 0.0;
  for (const Observation& o : obs) {
    const double e = ErrorOf(rig, o, prm, c0);
    sse += e * e;
  }
  return obs.empty() ? 0.0 : std::sqrt(sse / static_cast<double>(obs.size()));
}

std::string FrameWhere(int k) { return "frame " + std::to_string(k); }

}  // namespace

std::string SequenceAdjustmentOptions::Check() const {
  std::ostringstream why;
  const std::string t = triangulation.Check();
  if (!(loss_scale_px > 0 && std::isfinite(loss_scale_px)))
    why << "loss_scale_px must be > 0";
  else if (!(max_time_offset_s > 0 && std::isfinite(max_time_offset_s)))
    why << "max_time_offset_s must be > 0";
  else if (min_frames < 3)
    why << "min_frames must be >= 3";
  else if (min_observations_per_camera < 1)
    why << "min_observations_per_camera must be >= 1";
  else if (!(outlier_threshold_px >= 0 && std::isfinite(outlier_threshold_px)))
    why << "outlier_threshold_px must be >= 0 (0 = one round)";
  else if (max_iterations < 1)
    why << "max_iterations must be >= 1";
  else if (num_threads < 1)
    why << "num_threads must be >= 1";
  else if (!t.empty())
    why << "triangulation: " << t;
  else {
    for (std::size_t c = 0; c < initial_time_offsets_s.size(); ++c) {
      if (!std::isfinite(initial_time_offsets_s[c])) {
        why << "initial_time_offsets_s[" << c << "] is not finite";
        break;
      }
    }
    if (why.str().empty() && !initial_time_offsets_s.empty() && initial_time_offsets_s[0] != 0.0)
      why << "initial_time_offsets_s[0] must be 0 (camera 0 is the time reference)";
  }
  return why.str();
}

SequenceAdjustmentResult AdjustSequence(const CameraRig& rig,
                                        const std::vector<std::vector<FrameObservations>>& frames,
                                        int num_markers, const SequenceAdjustmentOptions& options) {
  const auto start_time = std::chrono::steady_clock::now();
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("", "sequence adjustment options", why);
  const int c_count = rig.num_cameras();
  const int f_count = static_cast<int>(frames.size());
  if (c_count < 2)
    ThrowInputError("", "sequence adjustment",
                    "the rig needs at least 2 cameras, found " + std::to_string(c_count));
  for (int c = 0; c < c_count; ++c) {
    const std::string cam_why = rig.cameras[c].camera.Validate();
    if (!cam_why.empty())
      ThrowInputError("", "camera " + std::to_string(c), "invalid intrinsics: " + cam_why);
  }
  if (num_markers < 1)
    ThrowInputError("", "sequence adjustment",
                    "num_markers must be >= 1, found " + std::to_string(num_markers));
  if (f_count < options.min_frames)
    ThrowInputError("", "sequence adjustment",
                    "needs at least " + std::to_string(options.min_frames) + " frames, found " +
                        std::to_string(f_count));
  if (!options.initial_time_offsets_s.empty() &&
      static_cast<int>(options.initial_time_offsets_s.size()) != c_count)
    ThrowInputError("", "sequence adjustment options",
                    "initial_time_offsets_s has " +
                        std::to_string(options.initial_time_offsets_s.size()) +
                        " entries, the rig has " + std::to_string(c_count) + " cameras");
  const Eigen::Vector3d centre0 = rig.cameras[0].cam_from_world.Inverse().translation;
  const Eigen::Vector3d centre1 = rig.cameras[1].cam_from_world.Inverse().translation;
  if (!((centre1 - centre0).norm() > 1e-6))
    ThrowInputError("", "camera 1",
                    "camera 1 has the same centre as camera 0; their distance fixes the scale");

  // Validate and index the observations: views[k][m] = (camera, pixel, timestamp).
  struct View {
    int camera;
    Eigen::Vector2d pixel;
    double timestamp_s;
  };
  std::vector<std::vector<std::vector<View>>> views(f_count,
                                                    std::vector<std::vector<View>>(num_markers));
  std::vector<double> t_ref(f_count, kNaN);
  for (int k = 0; k < f_count; ++k) {
    std::vector<bool> seen(c_count, false);
    double sum_t = 0.0;
    int n_t = 0;
    for (const FrameObservations& fo : frames[k]) {
      const int c = fo.camera.value;
      if (c < 0 || c >= c_count)
        ThrowInputError("", FrameWhere(k),
                        "observations of camera " + std::to_string(c) + ", the rig has " +
                            std::to_string(c_count) + " cameras");
      if (seen[c])
        ThrowInputError("", FrameWhere(k),
                        "observations of camera " + std::to_string(c) + " given twice");
      seen[c] = true;
      if (!std::isfinite(fo.timestamp_s))
        ThrowInputError("", FrameWhere(k),
                        "timestamp of camera " + std::to_string(c) + " is not finite");
      for (const Observation2D& o : fo.observations)
        if (!o.pixel_px.allFinite())
          ThrowInputError("", FrameWhere(k) + ", camera " + std::to_string(c),
                          "pixel of marker " + std::to_string(o.marker.value) +
                              " is not finite (NaN or infinity)");
      if (c == 0) t_ref[k] = fo.timestamp_s;
      sum_t += fo.timestamp_s;
      ++n_t;
      std::vector<int> count(num_markers, 0);
      for (const Observation2D& o : fo.observations)
        if (o.marker.value >= 0 && o.marker.value < num_markers) ++count[o.marker.value];
      for (const Observation2D& o : fo.observations) {
        const int m = o.marker.value;
        if (m < 0 || m >= num_markers || count[m] != 1) continue;
        views[k][m].push_back(View{c, o.pixel_px, fo.timestamp_s});
      }
    }
    if (!std::isfinite(t_ref[k]) && n_t > 0) t_ref[k] = sum_t / n_t;
  }
  double last_t = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < f_count; ++k) {
    if (!std::isfinite(t_ref[k])) continue;
    if (!(t_ref[k] > last_t))
      ThrowInputError("", FrameWhere(k), "reference times of the frames must increase");
    last_t = t_ref[k];
  }

  // Initial points.
  Parameters prm;
  prm.q.resize(c_count);
  prm.p.resize(c_count);
  prm.dt.assign(c_count, 0.0);
  for (int c = 0; c < c_count; ++c) {
    const Rigid3& cw = rig.cameras[c].cam_from_world;
    prm.q[c] = cw.rotation.normalized().coeffs();
    prm.p[c] = cw.Inverse().translation - centre0;
    if (!options.initial_time_offsets_s.empty()) prm.dt[c] = options.initial_time_offsets_s[c];
  }
  prm.x.assign(f_count, std::vector<Eigen::Vector3d>(num_markers, Eigen::Vector3d::Constant(kNaN)));
  prm.used.assign(f_count, std::vector<bool>(num_markers, false));
  std::vector<std::vector<std::vector<View>>> inlier_views(
      f_count, std::vector<std::vector<View>>(num_markers));
  for (int k = 0; k < f_count; ++k) {
    for (int m = 0; m < num_markers; ++m) {
      const std::vector<View>& v = views[k][m];
      if (v.size() < 2) continue;
      std::vector<PointView> pv;
      for (const View& w : v) pv.push_back(PointView{CameraId(w.camera), w.pixel});
      const TriangulationResult r = TriangulatePoint(rig, pv, options.triangulation);
      if (!r.ok()) continue;
      prm.x[k][m] = r.x_in_world_m;
      prm.used[k][m] = true;
      for (std::size_t i = 0; i < v.size(); ++i)
        if (r.inlier[i]) inlier_views[k][m].push_back(v[i]);
    }
  }

  // Motion model per observation, from the points in use and their inlier views. A point with
  // fewer than 2 inlier views, or (when time offsets are refined) without a tracked neighbour
  // frame, is dropped.
  auto tracked = [&](int k, int m) {
    return k >= 0 && k < f_count && prm.used[k][m] && std::isfinite(t_ref[k]);
  };
  std::vector<int> obs_per_camera(c_count, 0);
  auto build_observations = [&]() {
    std::vector<Observation> obs;
    obs_per_camera.assign(c_count, 0);
    for (int k = 0; k < f_count; ++k)
      for (int m = 0; m < num_markers; ++m)
        if (inlier_views[k][m].size() < 2) prm.used[k][m] = false;
    for (int k = 0; k < f_count; ++k) {
      for (int m = 0; m < num_markers; ++m) {
        if (!prm.used[k][m]) continue;
        const bool prev = tracked(k - 1, m), next = tracked(k + 1, m);
        if (!prev && !next && options.refine_time_offsets) {
          prm.used[k][m] = false;  // no velocity: cannot take part
          continue;
        }
        for (const View& w : inlier_views[k][m]) {
          Observation o;
          o.camera = w.camera;
          o.frame = k;
          o.marker = m;
          o.pixel_px = w.pixel;
          o.s0_s = w.timestamp_s - t_ref[k];
          if (prev && next) {
            o.kind = MotionKind::kCentral;
            o.frame_a = k - 1;
            o.frame_b = k + 1;
            o.inv_span_per_s = 1.0 / (t_ref[k + 1] - t_ref[k - 1]);
          } else if (prev || next) {
            o.kind = MotionKind::kOneSided;
            o.frame_a = prev ? k - 1 : k + 1;
            o.inv_span_per_s = 1.0 / (t_ref[o.frame_a] - t_ref[k]);
          }
          obs.push_back(o);
          ++obs_per_camera[w.camera];
        }
      }
    }
    return obs;
  };
  std::vector<Observation> obs = build_observations();
  // (A point dropped above had no tracked neighbour, so no kept observation refers to it.)
  if (options.refine_extrinsics || options.refine_time_offsets) {
    for (int c = 1; c < c_count; ++c) {
      if (obs_per_camera[c] < options.min_observations_per_camera)
        ThrowInputError(
            "", "camera " + std::to_string(c) + " ('" + rig.cameras[c].name + "')",
            "has " + std::to_string(obs_per_camera[c]) +
                " usable observations (points triangulated in 2 or more views" +
                std::string(options.refine_time_offsets ? " in consecutive frames" : "") +
                "), at least " + std::to_string(options.min_observations_per_camera) +
                " are needed to refine it");
    }
  }

  SequenceAdjustmentResult result;
  result.num_frames = f_count;
  result.num_observations = static_cast<int>(obs.size());
  for (int k = 0; k < f_count; ++k)
    for (int m = 0; m < num_markers; ++m) result.num_points += prm.used[k][m];
  result.initial_rms_px = RmsOf(obs, prm, rig, centre0);
  result.initial_points = PointsOf(prm, t_ref, obs, rig, centre0, num_markers);
  result.rig = rig;
  result.time_offsets_s = prm.dt;
  result.points = result.initial_points;
  result.final_rms_px = result.initial_rms_px;
  if (obs.empty()) {
    result.message = "no usable observations";
    return result;
  }

  auto solve = [&](const std::vector<Observation>& observations) {
    ceres::Problem problem;
    for (const Observation& o : observations) {
      const ObservationModel model = ModelOf(rig, o, centre0);
      ceres::LossFunction* loss =
          options.loss == RobustLoss::kHuber
              ? static_cast<ceres::LossFunction*>(new ceres::HuberLoss(options.loss_scale_px))
              : static_cast<ceres::LossFunction*>(new ceres::CauchyLoss(options.loss_scale_px));
      double* q = prm.q[o.camera].data();
      double* p = prm.p[o.camera].data();
      double* dt = &prm.dt[o.camera];
      double* xk = prm.x[o.frame][o.marker].data();
      switch (o.kind) {
        case MotionKind::kStatic:
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<StaticCost, 2, 4, 3, 3>(new StaticCost{model}), loss,
              q, p, xk);
          break;
        case MotionKind::kCentral:
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<CentralCost, 2, 4, 3, 1, 3, 3, 3>(
                  new CentralCost{model}),
              loss, q, p, dt, xk, prm.x[o.frame_a][o.marker].data(),
              prm.x[o.frame_b][o.marker].data());
          break;
        case MotionKind::kOneSided:
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<OneSidedCost, 2, 4, 3, 1, 3, 3>(
                                       new OneSidedCost{model}),
                                   loss, q, p, dt, xk, prm.x[o.frame_a][o.marker].data());
          break;
      }
    }
    for (int c = 0; c < c_count; ++c) {
      double* q = prm.q[c].data();
      double* p = prm.p[c].data();
      if (problem.HasParameterBlock(q)) {
        const bool fixed = c == 0 || !options.refine_extrinsics;
        if (fixed) {
          problem.SetParameterBlockConstant(q);
          problem.SetParameterBlockConstant(p);
        } else {
          problem.SetManifold(q, new ceres::EigenQuaternionManifold());
          if (!options.refine_positions)
            problem.SetParameterBlockConstant(p);
          else if (c == 1)
            problem.SetManifold(p, new ceres::SphereManifold<3>());
        }
      }
      if (problem.HasParameterBlock(&prm.dt[c]) && (c == 0 || !options.refine_time_offsets))
        problem.SetParameterBlockConstant(&prm.dt[c]);
    }

    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.sparse_linear_algebra_library_type =
        ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ? ceres::SUITE_SPARSE
                                                                              : ceres::EIGEN_SPARSE;
    so.max_num_iterations = options.max_iterations;
    so.num_threads = options.num_threads;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    so.function_tolerance = 1e-8;
    so.parameter_tolerance = 1e-8;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    return summary;
  };
  ceres::Solver::Summary summary = solve(obs);
  result.num_iterations = static_cast<int>(summary.iterations.size());
  if (summary.IsSolutionUsable() && options.outlier_threshold_px > 0) {
    // Second round: every view of every point in use, also those the initial triangulation
    // left out, is checked against the refined model; views beyond outlier_threshold_px are
    // dropped. A point that loses a view and keeps fewer than 3 is dropped: with 2 views,
    // which one is wrong cannot be told (two rays always meet along the epipolar line).
    std::vector<std::vector<int>> first_obs(f_count, std::vector<int>(num_markers, -1));
    for (std::size_t i = 0; i < obs.size(); ++i)
      if (first_obs[obs[i].frame][obs[i].marker] < 0)
        first_obs[obs[i].frame][obs[i].marker] = static_cast<int>(i);
    bool changed = false;
    for (int k = 0; k < f_count; ++k) {
      for (int m = 0; m < num_markers; ++m) {
        if (!prm.used[k][m] || first_obs[k][m] < 0) continue;
        Observation o = obs[first_obs[k][m]];  // the point's motion model
        std::vector<View> kept;
        for (const View& w : views[k][m]) {
          o.camera = w.camera;
          o.pixel_px = w.pixel;
          o.s0_s = w.timestamp_s - t_ref[k];
          if (ErrorOf(rig, o, prm, centre0) <= options.outlier_threshold_px) kept.push_back(w);
        }
        if (kept.size() < views[k][m].size() && kept.size() < 3) kept.clear();
        result.num_rejected_observations += static_cast<int>(views[k][m].size() - kept.size());
        std::vector<View>& current = inlier_views[k][m];
        bool same = kept.size() == current.size();
        for (std::size_t i = 0; same && i < kept.size(); ++i)
          same = kept[i].camera == current[i].camera;
        changed = changed || !same;
        current = kept;
      }
    }
    if (changed) {
      obs = build_observations();
      summary = solve(obs);
      result.num_iterations += static_cast<int>(summary.iterations.size());
    }
  }
  result.solver_report = summary.BriefReport();

  bool finite = true;
  for (int c = 0; c < c_count; ++c)
    finite = finite && prm.q[c].allFinite() && prm.p[c].allFinite() && std::isfinite(prm.dt[c]);
  std::ostringstream msg;
  if (!summary.IsSolutionUsable() || !finite) {
    msg << "the solver failed: " << summary.BriefReport();
    result.message = msg.str();
    result.solve_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
    return result;
  }
  for (int c = 1; c < c_count; ++c) {
    if (std::abs(prm.dt[c]) > options.max_time_offset_s) {
      msg << "the time offset of camera " << c << " came out as " << prm.dt[c] * 1e3
          << " ms, beyond max_time_offset_s (" << options.max_time_offset_s * 1e3
          << " ms): not observable from this data";
      result.message = msg.str();
      result.solve_time_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
      return result;
    }
  }
  for (int c = 1; c < c_count; ++c)
    result.rig.cameras[c].cam_from_world = CamFromWorld(prm, c, centre0);
  result.time_offsets_s = prm.dt;
  result.final_rms_px = RmsOf(obs, prm, rig, centre0);
  result.num_observations_final = static_cast<int>(obs.size());
  result.num_points_final = 0;
  for (int k = 0; k < f_count; ++k)
    for (int m = 0; m < num_markers; ++m) result.num_points_final += prm.used[k][m];
  result.points = PointsOf(prm, t_ref, obs, rig, centre0, num_markers);
  result.usable = true;
  msg << "reprojection RMS " << result.initial_rms_px << " -> " << result.final_rms_px
      << " px over " << result.num_observations << " observations of " << result.num_points
      << " points in " << f_count << " frames; second round: " << result.num_rejected_observations
      << " views rejected, " << result.num_observations_final << " observations of "
      << result.num_points_final << " points; " << result.num_iterations << " iterations";
  result.message = msg.str();
  result.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

}  // namespace meshsteer::reconstruct
