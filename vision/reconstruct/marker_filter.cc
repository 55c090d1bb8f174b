#include "vision/reconstruct/marker_filter.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace meshsteer::reconstruct {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Smoothing factor of a first-order low-pass with cutoff f (Hz) over a step dt (s).
double Alpha(double cutoff_hz, double dt_s) {
  const double tau = 1.0 / (2.0 * M_PI * cutoff_hz);
  return 1.0 / (1.0 + tau / dt_s);
}

bool PositiveFinite(double v) { return v > 0 && std::isfinite(v); }

}  // namespace

std::string LiveFilterOptions::Check() const {
  std::ostringstream why;
  if (!PositiveFinite(min_cutoff_hz))
    why << "min_cutoff_hz must be > 0";
  else if (!(beta_per_m >= 0 && std::isfinite(beta_per_m)))
    why << "beta_per_m must be >= 0";
  else if (!PositiveFinite(derivative_cutoff_hz))
    why << "derivative_cutoff_hz must be > 0";
  else if (!PositiveFinite(max_gap_s))
    why << "max_gap_s must be > 0";
  return why.str();
}

LiveMarkerFilter::LiveMarkerFilter(int num_markers, const LiveFilterOptions& options)
    : options_(options) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("", "live filter options", why);
  if (num_markers < 0)
    ThrowInputError("", "live filter",
                    "num_markers must be >= 0, found " + std::to_string(num_markers));
  state_.resize(static_cast<std::size_t>(num_markers));
}

void LiveMarkerFilter::Reset() {
  for (MarkerState& s : state_) s = MarkerState();
  has_time_ = false;
}

MarkerFrame LiveMarkerFilter::Filter(const MarkerFrame& in) {
  const int m_count = num_markers();
  std::ostringstream where;
  where << "frame at t = " << in.timestamp_s << " s";
  if (in.positions_m.cols() != m_count || static_cast<int>(in.valid.size()) != m_count)
    ThrowInputError("", where.str(),
                    "expected " + std::to_string(m_count) + " markers, found " +
                        std::to_string(in.positions_m.cols()) + " positions and " +
                        std::to_string(in.valid.size()) + " validity flags");
  if (!in.quality.empty() && static_cast<int>(in.quality.size()) != m_count)
    ThrowInputError("", where.str(),
                    "quality has " + std::to_string(in.quality.size()) + " entries, expected " +
                        std::to_string(m_count) + " or none");
  if (!std::isfinite(in.timestamp_s)) ThrowInputError("", where.str(), "timestamp is not finite");
  if (has_time_ && !(in.timestamp_s > last_time_s_)) {
    std::ostringstream msg;
    msg << "timestamps must increase; previous frame was at t = " << last_time_s_ << " s";
    ThrowInputError("", where.str(), msg.str());
  }
  for (int m = 0; m < m_count; ++m) {
    if (in.valid[m] && !in.positions_m.col(m).allFinite())
      ThrowInputError("", where.str() + ", marker " + std::to_string(m),
                      "a valid marker has a non-finite position (NaN or infinity)");
  }
  has_time_ = true;
  last_time_s_ = in.timestamp_s;

  MarkerFrame out;
  out.timestamp_s = in.timestamp_s;
  out.positions_m = Eigen::Matrix3Xd::Constant(3, m_count, kNaN);
  out.valid = in.valid;
  out.quality = in.quality;
  for (int m = 0; m < m_count; ++m) {
    MarkerState& s = state_[m];
    if (!in.valid[m]) {
      s.active = false;  // missing: restart when it comes back, never extrapolate
      continue;
    }
    const Eigen::Vector3d x = in.positions_m.col(m);
    const double dt = in.timestamp_s - s.last_time_s;
    if (!s.active || dt > options_.max_gap_s) {
      s.active = true;
      s.x_hat = x;
      s.v_hat.setZero();
    } else {
      const double a_d = Alpha(options_.derivative_cutoff_hz, dt);
      s.v_hat = a_d * (x - s.x_hat) / dt + (1.0 - a_d) * s.v_hat;
      const double cutoff = options_.min_cutoff_hz + options_.beta_per_m * s.v_hat.norm();
      const double a = Alpha(cutoff, dt);
      s.x_hat = a * x + (1.0 - a) * s.x_hat;
    }
    s.last_time_s = in.timestamp_s;
    out.positions_m.col(m) = s.x_hat;
  }
  return out;
}

std::string SmootherOptions::Check() const {
  std::ostringstream why;
  if (!PositiveFinite(cutoff_hz))
    why << "cutoff_hz must be > 0";
  else if (!(outlier_threshold_m >= 0 && std::isfinite(outlier_threshold_m)))
    why << "outlier_threshold_m must be >= 0 (0 = no outlier weights)";
  else if (robust_iterations < 1)
    why << "robust_iterations must be >= 1";
  return why.str();
}

namespace {

// Whittaker smoother of one segment: y is 3 x n (metres), t the n timestamps (increasing),
// weights n (>= 0). Returns 3 x n.
Eigen::Matrix3Xd SolveSegment(const Eigen::Matrix3Xd& y, const std::vector<double>& t,
                              const Eigen::VectorXd& weights, double lambda) {
  const int n = static_cast<int>(y.cols());
  const double h = (t.back() - t.front()) / (n - 1);
  std::vector<Eigen::Triplet<double>> d_entries;
  d_entries.reserve(static_cast<std::size_t>(3 * (n - 2)));
  for (int i = 1; i + 1 < n; ++i) {
    const double h1 = t[i] - t[i - 1];
    const double h2 = t[i + 1] - t[i];
    d_entries.emplace_back(i - 1, i - 1, 2.0 * h * h / (h1 * (h1 + h2)));
    d_entries.emplace_back(i - 1, i, -2.0 * h * h / (h1 * h2));
    d_entries.emplace_back(i - 1, i + 1, 2.0 * h * h / (h2 * (h1 + h2)));
  }
  Eigen::SparseMatrix<double> d(n - 2, n);
  d.setFromTriplets(d_entries.begin(), d_entries.end());
  Eigen::SparseMatrix<double> a = lambda * (Eigen::SparseMatrix<double>(d.transpose()) * d);
  for (int i = 0; i < n; ++i) a.coeffRef(i, i) += weights[i];
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
  MESHSTEER_CHECK(solver.info() == Eigen::Success) << "smoother factorisation failed, n = " << n;
  const Eigen::MatrixXd rhs = (y * weights.asDiagonal()).transpose();  // n x 3
  const Eigen::MatrixXd z = solver.solve(rhs);
  return z.transpose();
}

}  // namespace

SmoothingResult SmoothTrajectories(const MarkerTrajectories& in, const SmootherOptions& options) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("", "smoother options", why);
  SmoothingResult r;
  r.trajectories = in;
  const int f_count = in.num_frames();
  for (int m = 0; m < in.num_markers(); ++m) {
    int f = 0;
    while (f < f_count) {
      if (!in.valid(f, m)) {
        ++f;
        continue;
      }
      int end = f;
      while (end < f_count && in.valid(end, m)) ++end;
      const int n = end - f;
      r.num_values += n;
      if (n < 3) {
        ++r.num_short_segments;
        f = end;
        continue;
      }
      ++r.num_segments;
      std::vector<double> t(static_cast<std::size_t>(n));
      Eigen::Matrix3Xd y(3, n);
      for (int i = 0; i < n; ++i) {
        t[i] = in.timestamp_s(f + i);
        y.col(i) = in.position(f + i, m);
      }
      for (int i = 1; i < n; ++i) {
        if (!(t[i] > t[i - 1]))
          ThrowInputError("", AtFrame(static_cast<std::uint64_t>(f + i) + 1),
                          "timestamps must increase (marker '" + in.name(m) + "')");
      }
      const double h = (t.back() - t.front()) / (n - 1);
      const double nyquist_fraction = options.cutoff_hz * h;
      if (!(nyquist_fraction < 0.5)) {
        std::ostringstream msg;
        msg << "smoother cutoff " << options.cutoff_hz << " Hz is not below half the frame rate ("
            << 0.5 / h << " Hz) of the segment of marker '" << in.name(m) << "'";
        ThrowInputError("", AtFrame(static_cast<std::uint64_t>(f) + 1), msg.str());
      }
      const double g = 2.0 - 2.0 * std::cos(2.0 * M_PI * nyquist_fraction);
      const double lambda = 1.0 / (g * g);
      Eigen::VectorXd w = Eigen::VectorXd::Ones(n);
      Eigen::Matrix3Xd z = SolveSegment(y, t, w, lambda);
      if (options.outlier_threshold_m > 0) {
        const double c = options.outlier_threshold_m;
        for (int it = 0; it < options.robust_iterations; ++it) {
          Eigen::VectorXd next(n);
          int nonzero = 0;
          for (int i = 0; i < n; ++i) {
            const double u = (z.col(i) - y.col(i)).norm() / c;
            next[i] = u < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
            nonzero += next[i] > 0;
          }
          if (nonzero < 3) break;  // keep the last usable weights
          w = next;
          z = SolveSegment(y, t, w, lambda);
        }
      }
      for (int i = 0; i < n; ++i) {
        const bool outlier = options.outlier_threshold_m > 0 && w[i] == 0.0;
        if (outlier) ++r.num_outliers;
        if (outlier && options.mark_outliers_missing)
          r.trajectories.SetMissing(f + i, m);
        else
          r.trajectories.Set(f + i, m, z.col(i));
      }
      f = end;
    }
  }
  return r;
}

std::string SmoothingWarning(const SmoothingResult& result, const SmootherOptions& options,
                             double max_fraction) {
  if (!(options.outlier_threshold_m > 0) || result.num_values <= 0) return "";
  const double fraction = static_cast<double>(result.num_outliers) / result.num_values;
  if (!(fraction > max_fraction)) return "";
  char text[400];
  std::snprintf(text, sizeof(text),
                "%d of %d values (%.1f %%) were more than %.3g m off the smooth curve: more than "
                "%.3g %% are rarely outliers, so the markers probably move faster than a %.3g Hz "
                "cutoff follows; a higher cutoff keeps their motion",
                result.num_outliers, result.num_values, 100.0 * fraction, options.outlier_threshold_m,
                100.0 * max_fraction, options.cutoff_hz);
  return text;
}

}  // namespace meshsteer::reconstruct
