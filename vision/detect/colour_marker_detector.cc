#include "vision/detect/colour_marker_detector.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace meshsteer::detect {
namespace {

using Clock = std::chrono::steady_clock;

// Unit chroma direction (BGR, zero mean) of a fully saturated hue.
Eigen::Vector3d ChromaDirection(double hue_deg) {
  const double h = std::fmod(std::fmod(hue_deg, 360.0) + 360.0, 360.0) / 60.0;
  const double x = 1.0 - std::abs(std::fmod(h, 2.0) - 1.0);
  Eigen::Vector3d rgb;
  if (h < 1) rgb << 1, x, 0;
  else if (h < 2) rgb << x, 1, 0;
  else if (h < 3) rgb << 0, 1, x;
  else if (h < 4) rgb << 0, x, 1;
  else if (h < 5) rgb << x, 0, 1;
  else rgb << 1, 0, x;
  Eigen::Vector3d bgr(rgb[2], rgb[1], rgb[0]);
  bgr -= Eigen::Vector3d::Constant(bgr.mean());
  return bgr.normalized();
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

}  // namespace

OccludedSphereFit FitOccludedSphere(const std::vector<Eigen::Vector3d>& rays, double tolerance_rad,
                                    double min_angle_rad, double max_angle_rad,
                                    const OccludedSphereOptions& options) {
  OccludedSphereFit fit;
  const int n = static_cast<int>(rays.size());
  if (n < 12 || !(tolerance_rad > 0) || !(max_angle_rad > min_angle_rad)) return fit;
  // A ray is on the cone when |angle(axis, r) - angle| < tolerance, tested on the dot product
  // (no acos per ray): axis . r in (outer, inner); outside the cone when axis . r <= outer.
  struct Band {
    double inner, outer;
  };
  auto band = [&](double angle) {
    return Band{std::cos(std::max(0.0, angle - tolerance_rad)), std::cos(angle + tolerance_rad)};
  };
  auto on_cone = [](const Band& b, double c) { return c > b.outer && c < b.inner; };
  auto score = [&](const Eigen::Vector3d& axis, double angle, int* inliers, int* outside) {
    *inliers = *outside = 0;
    const Band b = band(angle);
    for (const Eigen::Vector3d& r : rays) {
      const double c = axis.dot(r);
      if (on_cone(b, c)) ++*inliers;
      else if (c <= b.outer) ++*outside;
    }
    return *inliers - 3 * *outside;
  };
  // RANSAC over triples of outline rays (a fixed linear congruential sequence: deterministic).
  // Three points on the unit sphere lie on one circle: the plane through them.
  std::uint32_t state = 2463534242u;
  auto next = [&]() {
    state = state * 1664525u + 1013904223u;
    return static_cast<int>((state >> 8) % static_cast<std::uint32_t>(n));
  };
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  double angle = 0;
  int best = std::numeric_limits<int>::min();
  for (int it = 0; it < options.iterations; ++it) {
    const int i = next(), j = next(), k = next();
    if (i == j || j == k || i == k) continue;
    Eigen::Vector3d a = (rays[j] - rays[i]).cross(rays[k] - rays[i]);
    if (!(a.norm() > 1e-14)) continue;
    a.normalize();
    if (a.dot(rays[i]) < 0) a = -a;
    const double ang = std::acos(std::clamp(a.dot(rays[i]), -1.0, 1.0));
    if (ang < min_angle_rad || ang > max_angle_rad) continue;
    int in, out;
    const int sc = score(a, ang, &in, &out);
    if (sc > best) {
      best = sc;
      axis = a;
      angle = ang;
      // Nearly the whole outline on one cone: a whole silhouette (the usual case), no need to
      // look further.
      if (in >= 0.9 * n && out == 0) break;
    }
  }
  if (!(angle > 0)) return fit;
  // Refit the plane of the inliers (total least squares), inliers re-chosen each pass.
  for (int pass = 0; pass < 6; ++pass) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    std::vector<const Eigen::Vector3d*> in;
    const Band b = band(angle);
    for (const Eigen::Vector3d& r : rays)
      if (on_cone(b, axis.dot(r))) in.push_back(&r);
    if (in.size() < 6) return fit;
    for (const Eigen::Vector3d* r : in) mean += *r;
    mean /= static_cast<double>(in.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d* r : in) cov += (*r - mean) * (*r - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d a = eig.eigenvectors().col(0);
    if (a.dot(mean) < 0) a = -a;
    const double ang = std::acos(std::clamp(a.dot(mean), -1.0, 1.0));
    if (!a.allFinite() || !std::isfinite(ang)) return fit;
    const double change = (a - axis).norm() + std::abs(ang - angle);
    axis = a;
    angle = ang;
    if (change < 1e-9) break;
  }
  int in = 0, out = 0;
  score(axis, angle, &in, &out);
  // The inliers' extent around the axis, in 10-degree bins.
  const Eigen::Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);
  std::array<bool, 36> bins{};
  const Band final_band = band(angle);
  for (const Eigen::Vector3d& r : rays) {
    if (!on_cone(final_band, axis.dot(r))) continue;
    const double t = std::atan2(r.dot(v), r.dot(u)) + M_PI;
    bins[static_cast<std::size_t>(std::clamp(static_cast<int>(t / (2 * M_PI) * 36), 0, 35))] = true;
  }
  fit.axis = axis;
  fit.angle_rad = angle;
  fit.arc_deg = 10.0 * static_cast<double>(std::count(bins.begin(), bins.end(), true));
  fit.inlier_fraction = static_cast<double>(in) / n;
  fit.outside_fraction = static_cast<double>(out) / n;
  fit.ok = angle >= min_angle_rad && angle <= max_angle_rad && fit.arc_deg >= options.min_arc_deg &&
           fit.inlier_fraction >= options.min_inlier_fraction && fit.outside_fraction <= options.max_outside_fraction;
  return fit;
}

double SphereSilhouetteOffset(double theta_rad, double alpha_rad) {
  const double s2 = std::sin(alpha_rad) * std::sin(alpha_rad);
  const double c = std::cos(theta_rad);
  return std::sin(theta_rad) * s2 / (c * (c * c - s2));
}

std::string ColourRange::Check() const {
  if (!std::isfinite(hue_deg) || hue_deg < 0 || hue_deg >= 360) return "hue_deg must be in [0, 360)";
  if (!std::isfinite(hue_tolerance_deg) || hue_tolerance_deg <= 0 || hue_tolerance_deg > 180) {
    return "hue_tolerance_deg must be in (0, 180]";
  }
  if (!std::isfinite(min_saturation) || min_saturation < 0 || min_saturation > 1) {
    return "min_saturation must be in [0, 1]";
  }
  if (!std::isfinite(min_value) || min_value < 0 || min_value > 1) return "min_value must be in [0, 1]";
  return "";
}

std::string ColourMarkerDetectorOptions::Check() const {
  if (colours.empty()) return "colours: at least one colour range is needed";
  for (std::size_t i = 0; i < colours.size(); ++i) {
    const std::string e = colours[i].Check();
    if (!e.empty()) return "colours[" + std::to_string(i) + "] ('" + colours[i].name + "'): " + e;
  }
  if (!std::isfinite(min_area_px) || min_area_px < 1) return "min_area_px must be >= 1";
  if (!std::isfinite(max_area_px) || max_area_px < min_area_px) return "max_area_px must be >= min_area_px";
  if (!std::isfinite(min_roundness) || min_roundness < 0 || min_roundness > 1) {
    return "min_roundness must be in [0, 1]";
  }
  if (!std::isfinite(min_fill) || min_fill < 0 || min_fill > 1) return "min_fill must be in [0, 1]";
  if (!std::isfinite(shading_spread) || shading_spread < 0) return "shading_spread must be >= 0";
  if (!std::isfinite(min_unmix_contrast_dn) || min_unmix_contrast_dn < 0) {
    return "min_unmix_contrast_dn must be >= 0";
  }
  if (!std::isfinite(background_choice_margin) || background_choice_margin < 0) {
    return "background_choice_margin must be >= 0";
  }
  if (!std::isfinite(background_choice_min_dn) || background_choice_min_dn < 0) {
    return "background_choice_min_dn must be >= 0";
  }
  if (!std::isfinite(max_fringe_area_ratio) || max_fringe_area_ratio < 0 || max_fringe_area_ratio > 1) {
    return "max_fringe_area_ratio must be in [0, 1]";
  }
  if (!std::isfinite(max_visible_fraction) || max_visible_fraction < 0 || max_visible_fraction > 1) {
    return "max_visible_fraction must be in [0, 1]";
  }
  const OccludedSphereOptions& oc = occluded_sphere;
  if (oc.iterations < 1 || !(oc.inlier_tolerance_px > 0) || !(oc.min_radius_px >= 0) ||
      !(oc.max_radius_ratio >= 1) || !(oc.min_arc_deg >= 0 && oc.min_arc_deg <= 360) ||
      !(oc.min_inlier_fraction >= 0 && oc.min_inlier_fraction <= 1) ||
      !(oc.max_outside_fraction >= 0 && oc.max_outside_fraction <= 1)) {
    return "occluded_sphere: need iterations >= 1, inlier_tolerance_px > 0, min_radius_px >= 0, "
           "max_radius_ratio >= 1, min_arc_deg in [0, 360], fractions in [0, 1]";
  }
  return "";
}

struct ColourMarkerDetector::Impl {
  ColourMarkerDetectorOptions options;
  cv::Mat bgr, hsv, bits, mask, labels, stats, centroids;
  std::vector<cv::Rect> boxes;  // per colour: the bounding box of its thresholded pixels
  cv::Point origin;             // of `labels` (the current colour's box) in the image

  // Thresholds colours [first, first + count) (count <= 8) in one pass over the HSV image: bit
  // c - first of `bits` is set where colour c's thresholds pass. Exactly the test
  //   |2 H - hue_deg| (wrapped) <= hue_tolerance_deg, S >= ceil(255 min_saturation),
  //   V >= ceil(255 min_value)
  // through per-channel tables; also records each colour's bounding box.
  void Classify(int first, int count) {
    std::uint8_t hue_bits[256] = {}, sat_bits[256] = {}, val_bits[256] = {};
    for (int i = 0; i < count; ++i) {
      const ColourRange& range = options.colours[static_cast<std::size_t>(first + i)];
      const std::uint8_t bit = static_cast<std::uint8_t>(1u << i);
      const int smin = static_cast<int>(std::ceil(range.min_saturation * 255.0));
      const int vmin = static_cast<int>(std::ceil(range.min_value * 255.0));
      for (int v = 0; v < 256; ++v) {
        double dh = std::abs(2.0 * v - range.hue_deg);
        dh = std::min(dh, 360.0 - dh);
        if (dh <= range.hue_tolerance_deg) hue_bits[v] |= bit;
        if (v >= smin) sat_bits[v] |= bit;
        if (v >= vmin) val_bits[v] |= bit;
      }
    }
    bits.create(hsv.rows, hsv.cols, CV_8UC1);
    std::vector<int> x0(8, hsv.cols), x1(8, -1), y0(8, hsv.rows), y1(8, -1);
    for (int y = 0; y < hsv.rows; ++y) {
      const std::uint8_t* p = hsv.ptr<std::uint8_t>(y);
      std::uint8_t* m = bits.ptr<std::uint8_t>(y);
      for (int x = 0; x < hsv.cols; ++x, p += 3) {
        unsigned b = hue_bits[p[0]] & sat_bits[p[1]] & val_bits[p[2]];
        m[x] = static_cast<std::uint8_t>(b);
        while (b) {
          const int i = __builtin_ctz(b);
          b &= b - 1;
          x0[i] = std::min(x0[i], x);
          x1[i] = std::max(x1[i], x);
          y0[i] = std::min(y0[i], y);
          y1[i] = y;
        }
      }
    }
    for (int i = 0; i < count; ++i) {
      boxes[static_cast<std::size_t>(first + i)] =
          x1[i] < 0 ? cv::Rect() : cv::Rect(x0[i], y0[i], x1[i] - x0[i] + 1, y1[i] - y0[i] + 1);
    }
  }

  // The component label at image pixel (x, y) of the current colour (0: none).
  int LabelAt(int x, int y) const {
    x -= origin.x;
    y -= origin.y;
    if (x < 0 || y < 0 || x >= labels.cols || y >= labels.rows) return 0;
    return labels.at<int>(y, x);
  }

  void DetectColour(int colour, const Camera* camera, ColourMarkerResult* result) {
    const ColourRange& range = options.colours[static_cast<std::size_t>(colour)];
    // Threshold (Classify), within the colour's bounding box: its components are the same as
    // in the whole image, in the same order.
    const cv::Rect box = boxes[static_cast<std::size_t>(colour)];
    if (box.empty()) return;
    cv::compare(bits(box) & cv::Scalar(1u << (colour % 8)), 0, mask, cv::CMP_NE);
    origin = box.tl();
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
    const Eigen::Vector3d dir = ChromaDirection(range.hue_deg);
    const int pad = 6;
    for (int k = 1; k < n; ++k) {
      const int area = stats.at<int>(k, cv::CC_STAT_AREA);
      if (area < options.min_area_px || area > options.max_area_px) {
        ++result->num_rejected_size;
        continue;
      }
      const int left = origin.x + stats.at<int>(k, cv::CC_STAT_LEFT);
      const int top = origin.y + stats.at<int>(k, cv::CC_STAT_TOP);
      const bool clipped = left <= 0 || top <= 0 || left + stats.at<int>(k, cv::CC_STAT_WIDTH) >= bgr.cols ||
                           top + stats.at<int>(k, cv::CC_STAT_HEIGHT) >= bgr.rows;
      const bool fit_on = camera && options.max_visible_fraction > 0;
      if (options.drop_clipped && clipped && !fit_on) {
        ++result->num_rejected_clipped;  // cut by the image border: its centroid is off
        continue;
      }
      const int x0 = std::max(0, left - pad);
      const int y0 = std::max(0, top - pad);
      const int x1 = std::min(bgr.cols, left + stats.at<int>(k, cv::CC_STAT_WIDTH) + pad);
      const int y1 = std::min(bgr.rows, top + stats.at<int>(k, cv::CC_STAT_HEIGHT) + pad);
      const cv::Rect roi(x0, y0, x1 - x0, y1 - y0);
      cv::Mat comp(roi.size(), CV_8UC1);  // 255 inside
      for (int y = 0; y < roi.height; ++y)
        for (int x = 0; x < roi.width; ++x)
          comp.at<std::uint8_t>(y, x) = LabelAt(x0 + x, y0 + y) == k ? 255 : 0;
      cv::Mat weights(roi.size(), CV_64F, cv::Scalar(0));
      if (options.coverage_weighted) {
        cv::Mat score(roi.size(), CV_64F), grey(roi.size(), CV_64F);
        for (int y = 0; y < roi.height; ++y) {
          const std::uint8_t* p = bgr.ptr<std::uint8_t>(y0 + y) + 3 * x0;
          for (int x = 0; x < roi.width; ++x, p += 3) {
            const double mean = (p[0] + p[1] + p[2]) / 3.0;
            grey.at<double>(y, x) = mean;
            score.at<double>(y, x) = (p[0] - mean) * dir[0] + (p[1] - mean) * dir[1] + (p[2] - mean) * dir[2];
          }
        }
        cv::Mat inner, band_outer, ring_inner, ring_outer;
        const cv::Mat k5 = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5));
        cv::erode(comp, inner, k5, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
        cv::dilate(comp, band_outer, k5);
        cv::dilate(comp, ring_inner, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(7, 7)));
        cv::dilate(comp, ring_outer, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(9, 9)));
        std::vector<double> ring, ring_grey, ratios, inner_scores;
        cv::Mat ring_mask(roi.size(), CV_8UC1, cv::Scalar(0));
        double inner_sum = 0, max_score = 0;
        int inner_count = 0;
        Eigen::Vector3d marker_bgr = Eigen::Vector3d::Zero();  // sum over the interior, then its direction
        for (int y = 0; y < roi.height; ++y) {
          for (int x = 0; x < roi.width; ++x) {
            const double s = score.at<double>(y, x);
            if (ring_outer.at<std::uint8_t>(y, x) && !ring_inner.at<std::uint8_t>(y, x) &&
                LabelAt(x0 + x, y0 + y) != k) {
              ring.push_back(s);
              ring_grey.push_back(grey.at<double>(y, x));
            }
            if (ring_inner.at<std::uint8_t>(y, x) && !band_outer.at<std::uint8_t>(y, x) &&
                LabelAt(x0 + x, y0 + y) != k) {
              ring_mask.at<std::uint8_t>(y, x) = 1;  // 3 px outside: the nearest background
            }
            if (inner.at<std::uint8_t>(y, x)) {
              const std::uint8_t* px = bgr.ptr<std::uint8_t>(y0 + y) + 3 * (x0 + x);
              marker_bgr += Eigen::Vector3d(px[0], px[1], px[2]);
              inner_sum += s;
              ++inner_count;
              inner_scores.push_back(s);
              if (grey.at<double>(y, x) > 4.0) ratios.push_back(s / grey.at<double>(y, x));
            }
            if (comp.at<std::uint8_t>(y, x)) max_score = std::max(max_score, s);
          }
        }
        if (marker_bgr.norm() > 0) marker_bgr.normalize();
        const double s_bg = Median(ring);
        const double s_inner_all = inner_count ? inner_sum / inner_count : max_score;
        // Shaded blobs (interior scores spread by more than shading_spread): coverage by
        // unmixing (see the header), alpha = 1 - (q g - s) / (q g_bg - s_bg), q = the marker's
        // score-to-grey ratio (interior median), g_bg, s_bg = the background just outside.
        double q = 0, unmix_denom = 0;
        bool unmix = false;
        if (options.shading_unmixing && inner_scores.size() >= 5 && ratios.size() >= 5) {
          std::sort(inner_scores.begin(), inner_scores.end());
          const double lo = inner_scores[inner_scores.size() / 10];
          const double hi = inner_scores[inner_scores.size() - 1 - inner_scores.size() / 10];
          q = Median(ratios);
          unmix_denom = q * Median(ring_grey) - s_bg;
          unmix = hi - lo > options.shading_spread * hi &&
                  unmix_denom >= std::max(options.min_unmix_contrast_dn, 0.25 * (s_inner_all - s_bg));
        }
        const Eigen::Vector2d blob_centre(origin.x + centroids.at<double>(k, 0) - x0,
                                          origin.y + centroids.at<double>(k, 1) - y0);
        // The background behind a pixel of the silhouette's band: the first ring pixels (3 x 3,
        // 3 px outside the blob) along a direction.
        struct BackgroundSample {
          bool ok = false;
          double grey = 0, score = 0;
          Eigen::Vector3d bgr = Eigen::Vector3d::Zero();
        };
        auto sample_along = [&](int x, int y, const Eigen::Vector2d& d) {
          BackgroundSample out;
          for (double t = 1.0; t <= 8.0; t += 0.5) {
            const int qx = static_cast<int>(std::lround(x + t * d.x()));
            const int qy = static_cast<int>(std::lround(y + t * d.y()));
            if (qx < 1 || qy < 1 || qx + 1 >= roi.width || qy + 1 >= roi.height) break;
            if (!ring_mask.at<std::uint8_t>(qy, qx)) continue;
            int cnt = 0;
            for (int dy = -1; dy <= 1; ++dy) {
              for (int dx = -1; dx <= 1; ++dx) {
                if (!ring_mask.at<std::uint8_t>(qy + dy, qx + dx)) continue;
                out.grey += grey.at<double>(qy + dy, qx + dx);
                out.score += score.at<double>(qy + dy, qx + dx);
                const std::uint8_t* px = bgr.ptr<std::uint8_t>(y0 + qy + dy) + 3 * (x0 + qx + dx);
                out.bgr += Eigen::Vector3d(px[0], px[1], px[2]);
                ++cnt;
              }
            }
            out.grey /= cnt;
            out.score /= cnt;
            out.bgr /= cnt;
            out.ok = true;
            break;
          }
          return out;
        };
        // How far the colour of pixel (x, y) is from every blend a m + b bg (a, b >= 0) of the
        // marker's colour direction m (any shading) and a background colour.
        auto misfit = [&](int x, int y, const Eigen::Vector3d& bg) {
          const std::uint8_t* cp = bgr.ptr<std::uint8_t>(y0 + y) + 3 * (x0 + x);
          const Eigen::Vector3d c(cp[0], cp[1], cp[2]);
          const double mm = marker_bgr.dot(marker_bgr), mb = marker_bgr.dot(bg), bb = bg.dot(bg);
          const double det = mm * bb - mb * mb;
          if (det > 1e-9 * mm * bb) {
            const double a = (bb * marker_bgr.dot(c) - mb * bg.dot(c)) / det;
            const double b = (mm * bg.dot(c) - mb * marker_bgr.dot(c)) / det;
            if (a >= 0 && b >= 0) return (c - a * marker_bgr - b * bg).squaredNorm();
          }
          // On the cone's boundary: the better one-sided fit.
          const double r0 = mm > 0 ? (c - marker_bgr * std::max(0.0, marker_bgr.dot(c) / mm)).squaredNorm() : c.squaredNorm();
          const double r1 = bb > 0 ? (c - bg * std::max(0.0, bg.dot(c) / bb)).squaredNorm() : c.squaredNorm();
          return std::min(r0, r1);
        };
        // The background behind a band pixel: outwards from the blob's centre, so that a
        // background edge behind the marker stays on its side; but where the edge runs along
        // the silhouette (a floor-wall line under a sphere), the ring outwards lies across it.
        // So the 8 compass directions are tried too, and one taken when the pixel's colour is a
        // blend of the marker's and that background clearly better: by more than the margin,
        // background_choice_margin times the median misfit of the outward choice over the
        // blob's own band pixels (the noise), and at least background_choice_min_dn squared.
        // The outward sample and its misfit per band pixel (index y * width + x):
        std::vector<BackgroundSample> outward_sample;
        std::vector<double> outward_misfit, outward_misfits;
        auto outward_of = [&](int x, int y) {
          const Eigen::Vector2d u = Eigen::Vector2d(x, y) - blob_centre;
          return u.norm() <= 0.5 ? BackgroundSample{} : sample_along(x, y, u.normalized());
        };
        if (unmix && options.background_choice) {
          outward_sample.resize(static_cast<std::size_t>(roi.area()));
          outward_misfit.assign(static_cast<std::size_t>(roi.area()), 0.0);
          for (int y = 0; y < roi.height; ++y)
            for (int x = 0; x < roi.width; ++x)
              if (!inner.at<std::uint8_t>(y, x) && band_outer.at<std::uint8_t>(y, x)) {
                const std::size_t i = static_cast<std::size_t>(y * roi.width + x);
                outward_sample[i] = outward_of(x, y);
                if (!outward_sample[i].ok) continue;
                outward_misfit[i] = misfit(x, y, outward_sample[i].bgr);
                if (LabelAt(x0 + x, y0 + y) == k) outward_misfits.push_back(outward_misfit[i]);
              }
        }
        const double choice_margin =
            outward_misfits.size() >= 8
                ? std::max(options.background_choice_margin * Median(outward_misfits),
                           options.background_choice_min_dn * options.background_choice_min_dn)
                : std::numeric_limits<double>::infinity();
        auto background_behind = [&](int x, int y) {
          if (outward_sample.empty()) return outward_of(x, y);
          const std::size_t i = static_cast<std::size_t>(y * roi.width + x);
          const BackgroundSample& best = outward_sample[i];
          if (!best.ok || !std::isfinite(choice_margin)) return best;
          const double outward = outward_misfit[i];
          if (outward <= choice_margin) return best;  // no other can be better by the margin
          double best_misfit = outward;
          BackgroundSample choice = best;
          for (int d = 0; d < 8; ++d) {
            const double ang = d * M_PI / 4;
            const BackgroundSample alt = sample_along(x, y, Eigen::Vector2d(std::cos(ang), std::sin(ang)));
            if (!alt.ok) continue;
            const double m = misfit(x, y, alt.bgr);
            if (m < best_misfit) {
              best_misfit = m;
              choice = alt;
            }
          }
          return best_misfit + choice_margin < outward ? choice : best;
        };
        // Local interior reference: mean interior score within a 7 x 7 window.
        cv::Mat inner_f, inner_score, sum_score, sum_count;
        inner.convertTo(inner_f, CV_64F, 1.0 / 255.0);
        cv::multiply(score, inner_f, inner_score);
        cv::boxFilter(inner_score, sum_score, CV_64F, cv::Size(7, 7), cv::Point(-1, -1), false,
                      cv::BORDER_CONSTANT);
        cv::boxFilter(inner_f, sum_count, CV_64F, cv::Size(7, 7), cv::Point(-1, -1), false,
                      cv::BORDER_CONSTANT);
        for (int y = 0; y < roi.height; ++y) {
          for (int x = 0; x < roi.width; ++x) {
            if (inner.at<std::uint8_t>(y, x)) {
              weights.at<double>(y, x) = 1.0;
            } else if (band_outer.at<std::uint8_t>(y, x)) {
              const int other = LabelAt(x0 + x, y0 + y);
              if (other != 0 && other != k) continue;  // another blob of this colour
              if (unmix) {
                double denom = unmix_denom;
                if (const BackgroundSample b = background_behind(x, y); b.ok) denom = q * b.grey - b.score;
                if (denom >= 0.5 * unmix_denom) {
                  const double residual = q * grey.at<double>(y, x) - score.at<double>(y, x);
                  weights.at<double>(y, x) = std::clamp(1.0 - residual / denom, 0.0, 1.0);
                  continue;
                }
              }
              const double c = sum_count.at<double>(y, x);
              const double s_in = c > 0.5 ? sum_score.at<double>(y, x) / c : s_inner_all;
              const double denom = s_in - s_bg;
              if (denom <= 1e-6) continue;
              weights.at<double>(y, x) = std::clamp((score.at<double>(y, x) - s_bg) / denom, 0.0, 1.0);
            }
          }
        }
      } else {
        comp.convertTo(weights, CV_64F, 1.0 / 255.0);
      }
      // Moments.
      double sw = 0, sx = 0, sy = 0;
      for (int y = 0; y < roi.height; ++y) {
        for (int x = 0; x < roi.width; ++x) {
          const double w = weights.at<double>(y, x);
          sw += w;
          sx += w * (x0 + x);
          sy += w * (y0 + y);
        }
      }
      if (sw <= 0) continue;
      const Eigen::Vector2d c(sx / sw, sy / sw);
      Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
      for (int y = 0; y < roi.height; ++y) {
        for (int x = 0; x < roi.width; ++x) {
          const double w = weights.at<double>(y, x);
          if (w <= 0) continue;
          const Eigen::Vector2d d(x0 + x - c.x(), y0 + y - c.y());
          cov += w * d * d.transpose();
        }
      }
      cov /= sw;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
      const double lmin = std::max(eig.eigenvalues()[0], 1e-12), lmax = std::max(eig.eigenvalues()[1], 1e-12);
      const double roundness = std::sqrt(lmin / lmax);
      // A uniform ellipse with semi-axes a, b has second moments a^2 / 4, b^2 / 4; the pixel
      // grid adds 1/12 px^2 per axis.
      const double a = 2 * std::sqrt(std::max(lmax - 1.0 / 12, 1e-12));
      const double b = 2 * std::sqrt(std::max(lmin - 1.0 / 12, 1e-12));
      const double fill = sw / (M_PI * a * b);
      // (The shape gates hold for partly hidden spheres too: letting those that FitOccludedSphere
      // places pass them gave ghosts and wrong identities on the rendered trot, docs/end-to-end.md.)
      const bool clipped_to_fit = options.drop_clipped && clipped;  // kept only if the fit places it
      if (!clipped_to_fit && (roundness < options.min_roundness || fill < options.min_fill)) {
        ++result->num_rejected_shape;
        continue;
      }
      ColourMarkerDetection det;
      det.colour_id = range.id;
      det.centre_px = c;
      det.area_px = sw;
      det.radius_px = std::sqrt(sw / M_PI);
      det.roundness = roundness;
      if (fit_on && det.radius_px >= options.occluded_sphere.min_radius_px) {
        FitPartlyHidden(*camera, comp, x0, y0, bgr.cols, bgr.rows, clipped, area, c, &det);
        if (det.circle_fit) ++result->num_circle_fits;
      }
      if (clipped_to_fit && !det.circle_fit) {
        ++result->num_rejected_clipped;
        continue;
      }
      if (camera && options.perspective_correction && !det.circle_fit) Correct(*camera, &det);
      result->markers.push_back(det);
    }
  }

  // A partly hidden sphere (see the header): the silhouette cone on the outline of component
  // `comp` (roi origin x0, y0; `area` pixels, centroid c; outline points on the image border
  // left out). Sets det's centre, radius and circle_fit when the blob is less than
  // max_visible_fraction of that silhouette, or cut by the image border (`clipped`).
  void FitPartlyHidden(const Camera& camera, const cv::Mat& comp, int x0, int y0, int image_cols,
                       int image_rows, bool clipped, int area, const Eigen::Vector2d& c,
                       ColourMarkerDetection* det) const {
    std::vector<Eigen::Vector3d> rays;
    for (int y = 0; y < comp.rows; ++y) {
      for (int x = 0; x < comp.cols; ++x) {
        if (!comp.at<std::uint8_t>(y, x)) continue;
        static constexpr int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
        for (int d = 0; d < 4; ++d) {
          const int qx = x + kDx[d], qy = y + kDy[d];
          if (qx >= 0 && qy >= 0 && qx < comp.cols && qy < comp.rows && comp.at<std::uint8_t>(qy, qx)) continue;
          // The image border cuts the blob there: no silhouette point.
          if (x0 + qx < 0 || y0 + qy < 0 || x0 + qx >= image_cols || y0 + qy >= image_rows) continue;
          if (const auto ray = camera.Unproject(Eigen::Vector2d(x0 + x + 0.5 * kDx[d], y0 + y + 0.5 * kDy[d])))
            rays.push_back(ray->normalized());
        }
      }
    }
    const OccludedSphereOptions& o = options.occluded_sphere;
    const double f = camera.fx();
    const double r_eq = std::sqrt(area / M_PI);
    const OccludedSphereFit fit =
        FitOccludedSphere(rays, o.inlier_tolerance_px / f, 0.6 * r_eq / f, o.max_radius_ratio * r_eq / f, o);
    if (!fit.ok) return;
    // The silhouette in pixels: the cone's rays projected (a 36-gon), its area by the shoelace.
    const Eigen::Vector3d u = fit.axis.unitOrthogonal(), v = fit.axis.cross(u);
    std::vector<Eigen::Vector2d> poly;
    for (int k = 0; k < 36; ++k) {
      const double t = 2 * M_PI * k / 36;
      const auto px = camera.Project(std::cos(fit.angle_rad) * fit.axis +
                                     std::sin(fit.angle_rad) * (std::cos(t) * u + std::sin(t) * v));
      if (!px || !px->allFinite()) return;
      poly.push_back(*px);
    }
    double twice_area = 0;
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const Eigen::Vector2d& a = poly[k];
      const Eigen::Vector2d& b = poly[(k + 1) % poly.size()];
      twice_area += a.x() * b.y() - a.y() * b.x();
    }
    const double silhouette_area = 0.5 * std::abs(twice_area);
    const auto centre = camera.Project(fit.axis);
    if (!centre || !centre->allFinite() || !(silhouette_area > 0)) return;
    const double radius = std::sqrt(silhouette_area / M_PI);
    // (A blob cut by the image border is placed by the fit however much of it is seen.)
    if (!(clipped || area < options.max_visible_fraction * silhouette_area) || !((*centre - c).norm() < radius))
      return;
    det->centre_px = *centre;
    det->radius_px = radius;
    det->circle_fit = true;
  }

  // Moves a silhouette centroid to the projection of the sphere's centre.
  static void Correct(const Camera& camera, ColourMarkerDetection* det) {
    const auto ray = camera.Unproject(det->centre_px);
    if (!ray) return;
    const Eigen::Vector2d m(ray->x(), ray->y());
    const double r = m.norm();
    if (r < 1e-9) return;
    Eigen::Matrix<double, 2, 3> j;
    if (!camera.Project(*ray, &j)) return;
    const double det_j = std::abs(j.leftCols<2>().determinant());
    if (det_j <= 0) return;
    const double ab = det->radius_px * det->radius_px / det_j;  // product of the semi-axes, normalised
    double theta = std::atan(r), s2 = 0;
    for (int it = 0; it < 8; ++it) {
      const double c2 = std::cos(theta) * std::cos(theta);
      for (int k = 0; k < 8; ++k) s2 = ab * std::pow(std::max(c2 - s2, 1e-12), 1.5) / std::sqrt(std::max(1 - s2, 1e-12));
      s2 = std::clamp(s2, 0.0, 0.25);
      theta = std::atan(r - SphereSilhouetteOffset(theta, std::asin(std::sqrt(s2))));
    }
    const Eigen::Vector2d corrected = m / r * std::tan(theta);
    const auto px = camera.Project(Eigen::Vector3d(corrected.x(), corrected.y(), 1.0));
    if (!px || !px->allFinite()) return;
    det->perspective_offset_px = (*px - det->centre_px).norm();
    det->centre_px = *px;
  }
};

ColourMarkerDetector::ColourMarkerDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ColourMarkerDetector::~ColourMarkerDetector() = default;

std::unique_ptr<ColourMarkerDetector> ColourMarkerDetector::Create(
    const ColourMarkerDetectorOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) ThrowInputError("ColourMarkerDetectorOptions", "", problem);
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  return std::unique_ptr<ColourMarkerDetector>(new ColourMarkerDetector(std::move(impl)));
}

ColourMarkerResult ColourMarkerDetector::Detect(const ImageView& image, const Camera* camera) {
  CheckImageOrThrow(image, "ColourMarkerDetector", (1u << 3) | (1u << 4));
  const auto t0 = Clock::now();
  const cv::Mat in(image.height, image.width, CV_8UC(image.channels),
                   const_cast<std::uint8_t*>(image.data), image.stride_bytes);
  if (image.channels == 4) cv::cvtColor(in, impl_->bgr, cv::COLOR_BGRA2BGR);
  else impl_->bgr = in;
  cv::cvtColor(impl_->bgr, impl_->hsv, cv::COLOR_BGR2HSV);
  ColourMarkerResult result;
  const int num_colours = static_cast<int>(impl_->options.colours.size());
  impl_->boxes.assign(impl_->options.colours.size(), cv::Rect());
  for (int first = 0; first < num_colours; first += 8) {
    impl_->Classify(first, std::min(8, num_colours - first));
    for (int c = first; c < std::min(first + 8, num_colours); ++c) impl_->DetectColour(c, camera, &result);
  }
  impl_->bgr.release();  // may alias the caller's pixels
  if (impl_->options.max_fringe_area_ratio > 0) {
    // Blobs touching a much larger blob of another colour: colour fringes at its rim.
    const std::vector<ColourMarkerDetection>& all = result.markers;
    std::vector<ColourMarkerDetection> kept;
    for (const ColourMarkerDetection& b : all) {
      const double rb = std::sqrt(b.area_px / M_PI);
      bool fringe = false;
      for (const ColourMarkerDetection& o : all) {
        if (o.colour_id == b.colour_id || !(b.area_px < impl_->options.max_fringe_area_ratio * o.area_px)) continue;
        fringe = (o.centre_px - b.centre_px).norm() < rb + std::sqrt(o.area_px / M_PI) + 1.5;
        if (fringe) break;
      }
      if (fringe) ++result.num_rejected_fringe;
      else kept.push_back(b);
    }
    result.markers = std::move(kept);
  }
  std::sort(result.markers.begin(), result.markers.end(),
            [](const ColourMarkerDetection& a, const ColourMarkerDetection& b) {
              return a.colour_id != b.colour_id ? a.colour_id < b.colour_id : a.area_px > b.area_px;
            });
  result.detect_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return result;
}

FrameObservations ToFrameObservations(const ColourMarkerResult& result, CameraId camera,
                                      std::int64_t frame_index, double timestamp_s) {
  FrameObservations obs;
  obs.camera = camera;
  obs.frame_index = frame_index;
  obs.timestamp_s = timestamp_s;
  for (const ColourMarkerDetection& d : result.markers) {
    obs.observations.push_back(
        Observation2D{MarkerId(d.colour_id), d.centre_px, d.roundness, d.radius_px});
  }
  return obs;
}

}  // namespace meshsteer::detect
