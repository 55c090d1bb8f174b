#include "vision/detect/edge_refine.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace meshsteer::detect {
namespace {

inline bool InImage(const GrayView& g, double x, double y) {
  return x >= 0.0 && y >= 0.0 && x <= g.width - 1 && y <= g.height - 1;
}

// Bilinear samples at p + (t0 + m * dt) * n, m = 0 .. count - 1, into out[]. The caller checks
// that both ends lie in the image (so every sample does, up to rounding).
void SampleSegment(const GrayView& g, const Eigen::Vector2d& p, const Eigen::Vector2d& n, double t0,
                   double dt, int count, double* out) {
  const int x_last = std::max(0, g.width - 2), y_last = std::max(0, g.height - 2);
  const std::size_t down = g.height > 1 ? g.stride : 0;
  const int right = g.width > 1 ? 1 : 0;
  for (int m = 0; m < count; ++m) {
    const double t = t0 + m * dt;
    const double x = p.x() + t * n.x(), y = p.y() + t * n.y();
    const int x0 = std::min(static_cast<int>(x), x_last), y0 = std::min(static_cast<int>(y), y_last);
    const unsigned char* r0 = g.data + static_cast<std::size_t>(y0) * g.stride + x0;
    const double fx = x - x0, fy = y - y0;
    const double top = r0[0] + fx * (r0[right] - r0[0]);
    const double bottom = r0[down] + fx * (r0[down + right] - r0[down]);
    out[m] = top + fy * (bottom - top);
  }
}

// Bilinear interpolation; nullopt outside [0, w-1] x [0, h-1].
inline std::optional<double> Bilinear(const GrayView& g, double x, double y) {
  if (!InImage(g, x, y)) return std::nullopt;
  double v = 0;
  SampleSegment(g, Eigen::Vector2d(x, y), Eigen::Vector2d::Zero(), 0.0, 0.0, 1, &v);
  return v;
}

struct Line {
  Eigen::Vector2d n = Eigen::Vector2d::UnitX();  // unit normal
  double rho = 0.0;                              // n . p = rho on the line
};

// Maps between pixels and the space where sides are straight (pixels, or normalised
// undistorted coordinates with a camera).
class FitSpace {
 public:
  explicit FitSpace(const Camera* camera) : camera_(camera) {}
  std::optional<Eigen::Vector2d> FromPixel(const Eigen::Vector2d& px) const {
    if (!camera_) return px;
    const auto ray = camera_->Unproject(px);
    if (!ray) return std::nullopt;
    return Eigen::Vector2d(ray->x(), ray->y());
  }
  std::optional<Eigen::Vector2d> ToPixel(const Eigen::Vector2d& p) const {
    if (!camera_) return p;
    return camera_->Project(Eigen::Vector3d(p.x(), p.y(), 1.0));
  }
  // Pixels per fit-space unit (for thresholds and reporting).
  double scale() const { return camera_ ? 0.5 * (camera_->fx() + camera_->fy()) : 1.0; }

 private:
  const Camera* camera_;
};

double Median(std::vector<double> v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

// Weighted total least squares with MAD-based outlier rejection.
bool FitLineRobust(const std::vector<Eigen::Vector2d>& pts, const std::vector<double>& w,
                   double min_threshold, double outlier_sigmas, int min_points, Line* line,
                   int* num_inliers, double* rms) {
  std::vector<char> keep(pts.size(), 1);
  for (int round = 0; round < 4; ++round) {
    double sw = 0;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    int n = 0;
    for (std::size_t j = 0; j < pts.size(); ++j) {
      if (!keep[j]) continue;
      sw += w[j];
      mean += w[j] * pts[j];
      ++n;
    }
    if (n < min_points || sw <= 0) return false;
    mean /= sw;
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (std::size_t j = 0; j < pts.size(); ++j) {
      if (!keep[j]) continue;
      const Eigen::Vector2d d = pts[j] - mean;
      cov += w[j] * d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    line->n = eig.eigenvectors().col(0).normalized();
    line->rho = line->n.dot(mean);
    std::vector<double> abs_res;
    abs_res.reserve(pts.size());
    double ss = 0;
    for (std::size_t j = 0; j < pts.size(); ++j) {
      if (!keep[j]) continue;
      const double r = line->n.dot(pts[j]) - line->rho;
      abs_res.push_back(std::abs(r));
      ss += r * r;
    }
    *num_inliers = n;
    *rms = std::sqrt(ss / n);
    if (round == 3) break;
    const double threshold = std::max(outlier_sigmas * 1.4826 * Median(abs_res), min_threshold);
    bool changed = false;
    for (std::size_t j = 0; j < pts.size(); ++j) {
      const bool k = std::abs(line->n.dot(pts[j]) - line->rho) <= threshold;
      if (k != static_cast<bool>(keep[j])) changed = true;
      keep[j] = k;
    }
    if (!changed) break;
  }
  return true;
}

double DistanceToLine(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  const Eigen::Vector2d d = (b - a).normalized();
  const Eigen::Vector2d q = p - a;
  return std::abs(d.x() * q.y() - d.y() * q.x());
}

// Homography from the unit square (0,0), (1,0), (1,1), (0,1) to the quad q[0..3] (DLT).
Eigen::Matrix3d UnitSquareTo(const std::array<Eigen::Vector2d, 4>& q) {
  static const double kU[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  Eigen::Matrix<double, 8, 8> a;
  Eigen::Matrix<double, 8, 1> b;
  for (int i = 0; i < 4; ++i) {
    const double u = kU[i][0], v = kU[i][1], x = q[static_cast<std::size_t>(i)].x(),
                 y = q[static_cast<std::size_t>(i)].y();
    a.row(2 * i) << u, v, 1, 0, 0, 0, -u * x, -v * x;
    a.row(2 * i + 1) << 0, 0, 0, u, v, 1, -u * y, -v * y;
    b(2 * i) = x;
    b(2 * i + 1) = y;
  }
  const Eigen::Matrix<double, 8, 1> h = a.fullPivLu().solve(b);
  Eigen::Matrix3d hm;
  hm << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1.0;
  return hm;
}

Eigen::Vector2d Apply(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  return q.hnormalized();
}

constexpr double kInnerEdgeReachPx = 2.5;   // see the band model in the fine rounds
constexpr double kModelSampleStepPx = 0.5;  // sample spacing of a band-model profile,
constexpr int kModelMinSamples = 16;        // but at least this many samples

inline double Phi(double z) { return 0.5 * std::erfc(-z * M_SQRT1_2); }
inline double PhiDensity(double z) { return 0.3989422804014327 * std::exp(-0.5 * z * z); }

// Least-squares fit of a profile y(x) to two blurred steps, at the unknown edge e and at e + d
// (d known: the border band's inner edge, towards the data cells):
//   y = A + B Phi((x - e) / s) + C Phi((x - e - d) / s),
// levels A, B, C, edge e and blur s free (Levenberg-Marquardt from e = 0 and s = *s; the levels
// start from linear least squares; *s is the fitted blur on return). B is the step's contrast.
// False if it ends at an absurd blur.
bool FitBlurredSteps(const std::vector<double>& x, const double* y, double d,
                     double* s, double* e, double* contrast) {
  const double s0 = std::clamp(*s, 0.3, 2.0);
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  const std::size_t n = x.size();
  if (n < 8) return false;
  // Cost at theta (A, B, C, e, s); with jtj / g: the Gauss-Newton normal equations.
  const auto evaluate = [&](const Vec5& t, Mat5* jtj, Vec5* g) {
    const double inv_s = 1.0 / t(4);
    double cost = 0;
    if (jtj) {
      jtj->setZero();
      g->setZero();
    }
    for (std::size_t m = 0; m < n; ++m) {
      const double z0 = (x[m] - t(3)) * inv_s, z1 = z0 - d * inv_s;
      const double p0 = Phi(z0), p1 = Phi(z1);
      const double r = y[m] - (t(0) + t(1) * p0 + t(2) * p1);
      cost += r * r;
      if (jtj) {
        const double f0 = PhiDensity(z0), f1 = PhiDensity(z1);
        Vec5 jr;
        jr << 1.0, p0, p1, -(t(1) * f0 + t(2) * f1) * inv_s, -(t(1) * f0 * z0 + t(2) * f1 * z1) * inv_s;
        jtj->selfadjointView<Eigen::Lower>().rankUpdate(jr);
        *g += r * jr;
      }
    }
    if (jtj) *jtj = jtj->selfadjointView<Eigen::Lower>();
    return cost;
  };
  Vec5 theta;
  theta << 0, 0, 0, 0, s0;
  Mat5 jtj;
  Vec5 g;
  evaluate(theta, &jtj, &g);  // at zero levels: g = J^T y, jtj's top-left 3 x 3 = the levels' normal matrix
  Eigen::Matrix3d levels = jtj.topLeftCorner<3, 3>();
  levels.diagonal().array() += 1e-9 * (1.0 + levels.diagonal().maxCoeff());
  theta.head<3>() = levels.ldlt().solve(g.head<3>());
  double cost = evaluate(theta, &jtj, &g);
  double mu = 1e-3;
  Mat5 trial_jtj;
  Vec5 trial_g;
  for (int it = 0; it < 15; ++it) {
    bool improved = false;
    for (int tries = 0; tries < 6 && !improved; ++tries) {
      Mat5 a = jtj;
      a.diagonal() += mu * jtj.diagonal() + Vec5::Constant(1e-12);
      const Vec5 step = a.ldlt().solve(g);
      const Vec5 t = theta + step;
      if (!step.allFinite() || !(t(4) > 0.15 && t(4) < 4.0)) {
        mu *= 10;
        continue;
      }
      const double c = evaluate(t, &trial_jtj, &trial_g);
      if (c < cost) {
        theta = t;
        cost = c;
        jtj = trial_jtj;
        g = trial_g;
        mu = std::max(mu * 0.3, 1e-9);
        improved = true;
        if (std::abs(step(3)) < 1e-3 && std::abs(step(4)) < 1e-2) it = 1000;
      } else {
        mu *= 10;
      }
    }
    if (!improved) break;
  }
  *e = theta(3);
  *contrast = theta(1);
  const bool ok = std::isfinite(*e) && theta(4) > 0.15 && theta(4) < 4.0;
  if (ok) *s = theta(4);
  return ok;
}

}  // namespace

std::string EdgeRefineOptions::Check() const {
  auto bad = [](double v) { return !std::isfinite(v); };
  if (bad(window_px) || window_px < 0.5 || window_px > 50) return "window_px must be in [0.5, 50]";
  if (bad(sample_step_px) || sample_step_px < 0.05 || sample_step_px > 20) {
    return "sample_step_px must be in [0.05, 20]";
  }
  if (bad(corner_margin_px) || corner_margin_px < 0) return "corner_margin_px must be >= 0";
  if (bad(min_contrast_dn) || min_contrast_dn < 0) return "min_contrast_dn must be >= 0";
  if (bad(outlier_sigmas) || outlier_sigmas <= 0) return "outlier_sigmas must be > 0";
  if (min_iterations < 1 || max_iterations < min_iterations || max_iterations > 50) {
    return "iterations: need 1 <= min_iterations <= max_iterations <= 50";
  }
  if (bad(convergence_px) || convergence_px < 0) return "convergence_px must be >= 0";
  if (min_points_per_side < 2) return "min_points_per_side must be >= 2";
  if (bad(max_corner_shift_px) || max_corner_shift_px <= 0) return "max_corner_shift_px must be > 0";
  if (bad(model_min_band_px) || model_min_band_px < 0.5) return "model_min_band_px must be >= 0.5";
  if (model_rounds < 1 || model_rounds > 10) return "model_rounds must be in [1, 10]";
  return "";
}

QuadRefinement RefineQuadEdges(const GrayView& gray, const std::array<Eigen::Vector2d, 4>& corners_px,
                               int cells_across, const EdgeRefineOptions& options,
                               const Camera* camera) {
  QuadRefinement out;
  out.corners_px = corners_px;
  if (gray.data == nullptr || gray.width < 2 || gray.height < 2) {
    out.failure = "empty image";
    return out;
  }
  for (const auto& c : corners_px) {
    if (!c.allFinite()) {
      out.failure = "non-finite corner";
      return out;
    }
  }
  const FitSpace space(camera);
  const double scale = space.scale();
  std::array<Eigen::Vector2d, 4> fit_corners;
  for (int i = 0; i < 4; ++i) {
    const auto f = space.FromPixel(corners_px[static_cast<std::size_t>(i)]);
    if (!f) {
      out.failure = "corner cannot be undistorted";
      return out;
    }
    fit_corners[static_cast<std::size_t>(i)] = *f;
  }
  const Eigen::Vector2d centre_px =
      0.25 * (corners_px[0] + corners_px[1] + corners_px[2] + corners_px[3]);
  cells_across = std::max(cells_across, 1);

  std::vector<Eigen::Vector2d> pts;
  std::vector<double> weights, contrasts;
  // One side's profiles: their samples in one buffer, reused across sides and rounds.
  struct Profile {
    Eigen::Vector2d point, normal;  // on the side; outward
    double inner = 0.0;  // band model: the inner edge's offset (0: the integral method)
    std::size_t first = 0, size = 0;  // samples[first, first + size)
  };
  std::vector<Profile> profiles;
  std::vector<double> samples;
  std::array<Line, 4> lines;
  std::array<Eigen::Vector2d, 4> px_corners = corners_px;
  // Rounds with the integral method until converged, then model_rounds with the band model.
  int model_rounds_done = 0;
  bool model_phase = false;
  const int model_rounds = options.model_inner_edges ? options.model_rounds : 0;
  for (int iter = 0; iter < options.max_iterations + model_rounds; ++iter) {
    for (int i = 0; i < 4; ++i) {
      const auto si = static_cast<std::size_t>(i), sj = static_cast<std::size_t>((i + 1) % 4);
      const Eigen::Vector2d& a_px = px_corners[si];
      const Eigen::Vector2d& b_px = px_corners[sj];
      const double side_px = (b_px - a_px).norm();
      // Width of the border band next to this side (the quad's extent across it / cells).
      const double across = std::min(DistanceToLine(a_px, b_px, px_corners[(si + 2) % 4]),
                                     DistanceToLine(a_px, b_px, px_corners[(si + 3) % 4]));
      const double half = std::max(1.0, std::min(options.window_px, 0.5 * across / cells_across));
      const double margin = options.corner_margin_px + 0.05 * side_px;
      const int num = static_cast<int>(std::floor((side_px - 2 * margin) / options.sample_step_px));
      if (side_px <= 0 || num < options.min_points_per_side) {
        out.failure = "side " + std::to_string(i) + " too short";
        out.corners_px = corners_px;
        return out;
      }
      // The first iteration locates the edge coarsely (the strongest step within a wider window,
      // as libapriltag's corners can be several pixels off on steep tilts); later ones refine.
      const bool coarse = iter == 0 && options.coarse_search;
      const double reach = coarse ? std::max(half, std::max(2.5, 0.9 * across / cells_across)) : half;
      const int num_steps = std::max(2, static_cast<int>(std::ceil(2 * reach / 0.25)));
      const double ds = 2 * reach / num_steps;
      pts.clear();
      weights.clear();
      contrasts.clear();
      const Eigen::Vector2d& fa = fit_corners[si];
      const Eigen::Vector2d& fb = fit_corners[sj];
      profiles.clear();
      samples.clear();
      // Band-model rounds: where the band's inner edge (one cell in) crosses each profile, from
      // the current quad (unit square -> fit space).
      Eigen::Matrix3d square_to_fit = Eigen::Matrix3d::Identity(), fit_to_square = square_to_fit;
      if (model_phase) {
        square_to_fit = UnitSquareTo(fit_corners);
        fit_to_square = square_to_fit.inverse();
      }
      // Side i of the unit square: a point on it moved `depth` inwards (and `along` along it).
      const auto inwards = [&](const Eigen::Vector2d& uv, double depth, double along) {
        switch (i) {
          case 0: return Eigen::Vector2d(uv.x() + along, depth);
          case 1: return Eigen::Vector2d(1.0 - depth, uv.y() + along);
          case 2: return Eigen::Vector2d(uv.x() + along, 1.0 - depth);
          default: return Eigen::Vector2d(depth, uv.y() + along);
        }
      };
      for (int k = 0; k < num; ++k) {
        const double t = (margin + (k + 0.5) * (side_px - 2 * margin) / num) / side_px;
        const double dt = 0.5 / side_px;
        const auto p = space.ToPixel(fa + t * (fb - fa));
        const auto p_minus = space.ToPixel(fa + (t - dt) * (fb - fa));
        const auto p_plus = space.ToPixel(fa + (t + dt) * (fb - fa));
        if (!p || !p_minus || !p_plus) continue;
        const Eigen::Vector2d tangent = (*p_plus - *p_minus).normalized();
        Eigen::Vector2d normal(-tangent.y(), tangent.x());
        if (normal.dot(*p - centre_px) < 0) normal = -normal;  // outwards
        // The profile spans [start, reach] along the normal; with the band model it begins half
        // a cell beyond the inner edge.
        double start = -reach;
        int steps = num_steps;
        double inner = 0.0;  // where the ray p + tau * normal meets the band's inner edge
        if (model_phase) {
          const Eigen::Vector2d uv = Apply(fit_to_square, fa + t * (fb - fa));
          const double f = 1.0 / cells_across;
          const auto q0 = space.ToPixel(Apply(square_to_fit, inwards(uv, f, -0.02)));
          const auto q1 = space.ToPixel(Apply(square_to_fit, inwards(uv, f, 0.02)));
          if (q0 && q1) {
            const Eigen::Vector2d dq = *q1 - *q0, w0 = *q0 - *p;
            const double den = normal.x() * dq.y() - normal.y() * dq.x();
            if (std::abs(den) > 1e-9 * dq.norm()) {
              const double tau = (w0.x() * dq.y() - w0.y() * dq.x()) / den;
              // Modelled only where the inner edge's blur reaches the integral window (within
              // kInnerEdgeReachPx of its inner end); farther in, the integral is unbiased.
              if (tau < -options.model_min_band_px && -tau - half < kInnerEdgeReachPx) {
                inner = tau;
                start = tau - half;
                steps = std::max(kModelMinSamples, static_cast<int>(std::ceil((reach - start) / kModelSampleStepPx)));
              }
            }
          }
        }
        // A profile leaving the image is dropped; the segment is inside if its ends are.
        const double dstep = (reach - start) / steps;
        const Eigen::Vector2d q0 = *p + start * normal, q1 = *p + (start + steps * dstep) * normal;
        if (!InImage(gray, q0.x(), q0.y()) || !InImage(gray, q1.x(), q1.y())) continue;
        Profile pr;
        pr.point = *p;
        pr.normal = normal;
        pr.inner = inner;  // 0: integral method (band too narrow, or too wide to matter)
        pr.first = samples.size();
        pr.size = static_cast<std::size_t>(steps) + 1;
        samples.resize(pr.first + pr.size);
        SampleSegment(gray, *p, normal, start, dstep, steps + 1, samples.data() + pr.first);
        profiles.push_back(pr);
      }
      int rising = 0;
      for (const Profile& pr : profiles) rising += samples[pr.first + pr.size - 1] > samples[pr.first];
      const double polarity = 2 * rising >= static_cast<int>(profiles.size()) ? 1.0 : -1.0;
      double sigma_guess = 0.7;  // the blur of the last fitted profile (a warm start)
      std::vector<double> xs;    // a band-model profile's sample offsets
      for (std::size_t k = 0; k < profiles.size(); ++k) {
        const Profile& prof = profiles[k];
        const double* pr = samples.data() + prof.first;
        const std::size_t size = prof.size;
        double e = 0, contrast = 0;
        if (coarse) {
          // Strongest step of the side's polarity, parabola through the derivative's peak.
          int best = -1;
          double best_d = 0;
          for (int m = 1; m + 1 < static_cast<int>(size); ++m) {
            const double d = polarity * (pr[static_cast<std::size_t>(m) + 1] - pr[static_cast<std::size_t>(m) - 1]);
            if (d > best_d) {
              best_d = d;
              best = m;
            }
          }
          if (best < 2 || best + 2 >= static_cast<int>(size)) continue;
          const auto d_at = [&](int m) {
            return polarity * (pr[static_cast<std::size_t>(m) + 1] - pr[static_cast<std::size_t>(m) - 1]);
          };
          const double dm = d_at(best - 1), d0 = d_at(best), dp = d_at(best + 1);
          const double curv = dm - 2 * d0 + dp;
          const double off = curv < 0 ? std::clamp(0.5 * (dm - dp) / curv, -0.5, 0.5) : 0.0;
          e = -reach + (best + off) * ds;
          // Contrast: the levels one border half-cell either side of the step.
          const int w = std::max(1, static_cast<int>(std::lround(half / ds)));
          const int lo = std::max(0, best - w), hi = std::min(static_cast<int>(size) - 1, best + w);
          contrast = pr[static_cast<std::size_t>(hi)] - pr[static_cast<std::size_t>(lo)];
        } else if (model_phase && prof.inner != 0.0) {
          const double start = prof.inner - half;
          const double dstep = (reach - start) / static_cast<double>(size - 1);
          xs.resize(size);
          for (std::size_t m = 0; m < size; ++m) xs[m] = start + static_cast<double>(m) * dstep;
          if (!FitBlurredSteps(xs, pr, prof.inner, &sigma_guess, &e, &contrast)) continue;
          if (!(std::abs(e) < reach)) continue;
        } else {
          double integral = 0;
          for (std::size_t m = 0; m + 1 < size; ++m) integral += 0.5 * (pr[m] + pr[m + 1]);
          integral *= ds;
          const double dark = pr[0], light = pr[size - 1];
          contrast = light - dark;
          if (std::abs(dark - light) < 1e-9) continue;
          e = (integral - dark * reach - light * reach) / (dark - light);
          if (!(std::abs(e) < reach)) continue;
        }
        if (std::abs(contrast) < std::max(options.min_contrast_dn, 1e-6)) continue;
        const auto f = space.FromPixel(prof.point + e * prof.normal);
        if (!f) continue;
        pts.push_back(*f);
        weights.push_back(std::abs(contrast));
        contrasts.push_back(contrast);
      }
      // Keep the side's majority polarity.
      int positive = 0;
      for (double c : contrasts) positive += c > 0;
      const bool want_positive = 2 * positive >= static_cast<int>(contrasts.size());
      std::vector<Eigen::Vector2d> kept;
      std::vector<double> kept_w;
      for (std::size_t j = 0; j < pts.size(); ++j) {
        if ((contrasts[j] > 0) == want_positive) {
          kept.push_back(pts[j]);
          kept_w.push_back(weights[j]);
        }
      }
      int inliers = 0;
      double rms = 0;
      if (!FitLineRobust(kept, kept_w, 0.05 / scale, options.outlier_sigmas,
                         options.min_points_per_side, &lines[si], &inliers, &rms)) {
        out.failure = "side " + std::to_string(i) + ": too few edge points (" +
                      std::to_string(kept.size()) + ")";
        out.corners_px = corners_px;
        return out;
      }
      out.edge_points[si] = inliers;
      out.edge_rms_px[si] = rms * scale;
    }
    // Corners: intersections of adjacent sides.
    double max_move = 0;
    for (int i = 0; i < 4; ++i) {
      const Line& l0 = lines[static_cast<std::size_t>((i + 3) % 4)];
      const Line& l1 = lines[static_cast<std::size_t>(i)];
      Eigen::Matrix2d a;
      a << l0.n.transpose(), l1.n.transpose();
      const double det = a.determinant();
      if (std::abs(det) < 1e-3) {
        out.failure = "sides " + std::to_string((i + 3) % 4) + " and " + std::to_string(i) +
                      " are nearly parallel";
        out.corners_px = corners_px;
        return out;
      }
      const Eigen::Vector2d x = a.inverse() * Eigen::Vector2d(l0.rho, l1.rho);
      const auto px = space.ToPixel(x);
      if (!px || !px->allFinite() ||
          (*px - corners_px[static_cast<std::size_t>(i)]).norm() > options.max_corner_shift_px) {
        out.failure = "corner " + std::to_string(i) + " moved more than max_corner_shift_px";
        out.corners_px = corners_px;
        return out;
      }
      max_move = std::max(max_move, (*px - px_corners[static_cast<std::size_t>(i)]).norm());
      fit_corners[static_cast<std::size_t>(i)] = x;
      px_corners[static_cast<std::size_t>(i)] = *px;
    }
    if (model_phase) {
      if (++model_rounds_done >= model_rounds || max_move < options.convergence_px) break;
    } else if ((iter + 1 >= options.min_iterations && max_move < options.convergence_px) ||
               iter + 1 >= options.max_iterations) {
      if (model_rounds == 0) break;
      model_phase = true;
    }
  }
  // Sanity check of the result: half a border cell inside each side must be as dark as inside
  // the others (the band is one colour all round), else a side snapped to another edge (e.g.
  // the outer edge of the white margin, where libapriltag's quad sometimes lies on shaded,
  // steeply tilted tags).
  std::array<double, 4> inner{}, outer{};
  double polarity = 0;
  for (int i = 0; i < 4; ++i) {
    const auto si = static_cast<std::size_t>(i), sj = static_cast<std::size_t>((i + 1) % 4);
    const Eigen::Vector2d a = px_corners[si], b = px_corners[sj];
    const double across = std::min(DistanceToLine(a, b, px_corners[(si + 2) % 4]),
                                   DistanceToLine(a, b, px_corners[(si + 3) % 4]));
    const double offset = 0.5 * across / cells_across;
    Eigen::Vector2d normal(-(b - a).y(), (b - a).x());
    normal.normalize();
    if (normal.dot(0.5 * (a + b) - centre_px) < 0) normal = -normal;
    double si_sum = 0, so_sum = 0;
    int n = 0;
    for (int k = 0; k < 16; ++k) {
      const Eigen::Vector2d p = a + (0.2 + 0.6 * k / 15.0) * (b - a);
      const auto vi = Bilinear(gray, (p - offset * normal).x(), (p - offset * normal).y());
      const auto vo = Bilinear(gray, (p + offset * normal).x(), (p + offset * normal).y());
      if (!vi || !vo) continue;
      si_sum += *vi;
      so_sum += *vo;
      ++n;
    }
    if (n == 0) continue;
    inner[si] = si_sum / n;
    outer[si] = so_sum / n;
    polarity += outer[si] - inner[si];
  }
  const double sign = polarity >= 0 ? 1.0 : -1.0;
  std::array<double, 4> contrast{};
  double darkest = sign * inner[0];
  for (int i = 0; i < 4; ++i) {
    contrast[static_cast<std::size_t>(i)] = sign * (outer[static_cast<std::size_t>(i)] - inner[static_cast<std::size_t>(i)]);
    darkest = std::min(darkest, sign * inner[static_cast<std::size_t>(i)]);
  }
  std::array<double, 4> sorted = contrast;
  std::sort(sorted.begin(), sorted.end());
  const double typical = 0.5 * (sorted[1] + sorted[2]);
  for (int i = 0; i < 4; ++i) {
    if (sign * inner[static_cast<std::size_t>(i)] - darkest > 0.35 * typical) {
      out.failure = "side " + std::to_string(i) + ": the border band inside it is not dark";
      out.corners_px = corners_px;
      return out;
    }
  }
  out.ok = true;
  out.corners_px = px_corners;
  return out;
}

}  // namespace meshsteer::detect
