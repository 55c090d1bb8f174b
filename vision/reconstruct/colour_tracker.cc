#include "vision/reconstruct/colour_tracker.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>

#include "core/error.h"

namespace meshsteer::reconstruct {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One detection of the colour in one camera entry.
struct Blob {
  Eigen::Vector2d px = Eigen::Vector2d::Zero();
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // undistorted normalised
  double size_px = 0.0;  // 0: unknown
  bool ok = false;
};

struct Candidate {
  std::vector<int> blob_of_entry;  // per camera entry: blob index or -1
  std::vector<double> size_ratio_of_entry;  // per camera entry: blob size / a whole sphere's (NaN: unknown)
  int views = 0;
  int whole_views = 0;   // views whose blob is not a sliver
  bool in_gate = false;  // near a tracked marker's predicted position
  double prediction_distance = kInf;  // to the nearest such position (metres)
  double error_px = 0;  // sum of reprojection errors
};

double ReprojectionError(const CameraRig& rig, CameraId camera, const Eigen::Vector3d& x,
                         const Eigen::Vector2d& px) {
  const RigCamera& c = rig.camera(camera);
  const Eigen::Vector3d in_cam = c.cam_from_world * x;
  if (!(in_cam.z() > 1e-6)) return kInf;
  const std::optional<Eigen::Vector2d> p = c.camera.Project(in_cam);
  return p ? (*p - px).norm() : kInf;
}

// Best assignment of markers to points (cost[m][p], kInf = not allowed) maximising the number
// assigned, then minimising the summed cost. Exhaustive for small sets, greedy otherwise.
std::vector<int> Assign(const std::vector<std::vector<double>>& cost, int num_points) {
  const int n = static_cast<int>(cost.size());
  std::vector<int> best(n, -1), current(n, -1);
  if (n <= 6 && num_points <= 8) {
    int best_count = -1;
    double best_cost = kInf;
    std::vector<bool> used(num_points, false);
    std::function<void(int, int, double)> search = [&](int m, int count, double sum) {
      if (m == n) {
        if (count > best_count || (count == best_count && sum < best_cost)) {
          best_count = count;
          best_cost = sum;
          best = current;
        }
        return;
      }
      current[m] = -1;
      search(m + 1, count, sum);
      for (int p = 0; p < num_points; ++p) {
        if (used[p] || !(cost[m][p] < kInf)) continue;
        used[p] = true;
        current[m] = p;
        search(m + 1, count + 1, sum + cost[m][p]);
        used[p] = false;
        current[m] = -1;
      }
    };
    search(0, 0, 0.0);
    return best;
  }
  std::vector<std::tuple<double, int, int>> pairs;
  for (int m = 0; m < n; ++m)
    for (int p = 0; p < num_points; ++p)
      if (cost[m][p] < kInf) pairs.emplace_back(cost[m][p], m, p);
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> used(num_points, false);
  for (const auto& [c, m, p] : pairs)
    if (best[m] < 0 && !used[p]) {
      best[m] = p;
      used[p] = true;
    }
  return best;
}

// The best similarity transform (4 x 4) mapping the reference points onto the points, and its
// RMS residual (kInf, identity transform, with fewer than 4 pairs).
Eigen::Matrix4d SimilarityFit(const std::vector<Eigen::Vector3d>& reference,
                              const std::vector<Eigen::Vector3d>& points, double* residual) {
  const int n = static_cast<int>(reference.size());
  if (n < 4) {
    *residual = kInf;
    return Eigen::Matrix4d::Identity();
  }
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (int i = 0; i < n; ++i) {
    a.col(i) = reference[i];
    b.col(i) = points[i];
  }
  const Eigen::Matrix4d t = Eigen::umeyama(a, b, true);
  const Eigen::Matrix3Xd mapped = (t.topLeftCorner<3, 3>() * a).colwise() + t.topRightCorner<3, 1>();
  *residual = std::sqrt((mapped - b).colwise().squaredNorm().mean());
  return t;
}

}  // namespace

std::string ColourTrackerOptions::Check() const {
  if (!(max_pair_error_px > 0)) return "max_pair_error_px must be > 0";
  if (!(max_speed_m_s > 0)) return "max_speed_m_s must be > 0";
  if (!(min_gate_m > 0) || !(max_gate_m >= min_gate_m)) return "need 0 < min_gate_m <= max_gate_m";
  if (max_prediction_frames < 0) return "max_prediction_frames must be >= 0";
  if (!(min_start_fraction > 0 && min_start_fraction <= 1)) return "min_start_fraction must be in (0, 1]";
  if (!(start_margin >= 1)) return "start_margin must be >= 1";
  if (!(min_separation_m >= 0)) return "min_separation_m must be >= 0";
  if (relabel_after_frames < 0) return "relabel_after_frames must be >= 0";
  if (!(max_acceleration_m_s2 > 0)) return "max_acceleration_m_s2 must be > 0";
  if (!(sphere_radius_m >= 0) || !std::isfinite(sphere_radius_m)) return "sphere_radius_m must be >= 0";
  if (!(min_size_ratio >= 0 && max_size_ratio > min_size_ratio)) return "need 0 <= min_size_ratio < max_size_ratio";
  if (!(whole_size_ratio >= 0 && whole_size_ratio <= 10)) return "whole_size_ratio must be in [0, 10]";
  if (!(partial_sigma_per_tenth >= 0 && partial_sigma_per_tenth <= 1000))
    return "partial_sigma_per_tenth must be in [0, 1000]";
  return triangulation.Check();
}

ColourMarkerTracker::ColourMarkerTracker(const CameraRig& rig, std::vector<int> marker_colour,
                                         Eigen::Matrix3Xd reference_layout,
                                         const ColourTrackerOptions& options)
    : rig_(rig), marker_colour_(std::move(marker_colour)), layout_(std::move(reference_layout)),
      options_(options) {
  if (const std::string why = options_.Check(); !why.empty())
    ThrowInputError("colour tracker options", "", why);
  const int m = static_cast<int>(marker_colour_.size());
  if (m == 0) ThrowInputError("colour tracker", "", "no markers");
  if (rig_.num_cameras() < 2) ThrowInputError("colour tracker", "", "needs a rig of 2 or more cameras");
  if (layout_.cols() != 0 && layout_.cols() != m)
    ThrowInputError("colour tracker", "",
                    "the reference layout has " + std::to_string(layout_.cols()) +
                        " markers, the spec " + std::to_string(m));
  std::map<int, int> count;
  for (int c : marker_colour_) ++count[c];
  for (const auto& [c, n] : count) {
    colours_.push_back(c);
    if (n > 1 && layout_.cols() == 0)
      ThrowInputError("colour tracker", "",
                      std::to_string(n) + " markers share colour " + std::to_string(c) +
                          ": their identities need a reference layout (marker positions in one "
                          "pose, e.g. from the mesh the spec's vertices belong to)");
  }
  for (int c : marker_colour_)
    colour_index_.push_back(static_cast<int>(std::lower_bound(colours_.begin(), colours_.end(), c) - colours_.begin()));
  ForgetMarkers();
  // The layout's RMS radius (about its centre), for the inlier tolerance of layout fits.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  int n = 0;
  for (Eigen::Index k = 0; k < layout_.cols(); ++k)
    if (layout_.col(k).allFinite()) {
      centre += layout_.col(k);
      ++n;
    }
  centre /= std::max(n, 1);
  for (Eigen::Index k = 0; k < layout_.cols(); ++k)
    if (layout_.col(k).allFinite()) layout_radius_ += (layout_.col(k) - centre).squaredNorm();
  layout_radius_ = std::sqrt(layout_radius_ / std::max(n, 1));
}

Eigen::Matrix4d ColourMarkerTracker::FitLayoutToAll(const std::vector<std::vector<Point>>& points,
                                                    const std::vector<int>& point_of_marker,
                                                    double* residual) const {
  std::vector<Eigen::Vector3d> ref, pts;
  for (int k = 0; k < static_cast<int>(point_of_marker.size()); ++k)
    if (point_of_marker[k] >= 0 && layout_.col(k).allFinite()) {
      ref.push_back(layout_.col(k));
      pts.push_back(points[ColourIndex(k)][point_of_marker[k]].x);
    }
  return SimilarityFit(ref, pts, residual);
}

ColourMarkerTracker::LayoutFit ColourMarkerTracker::FitLayout(
    const std::vector<std::vector<Point>>& points, const std::vector<int>& point_of_marker) const {
  LayoutFit fit;
  std::vector<int> ks;
  for (int k = 0; k < static_cast<int>(point_of_marker.size()); ++k)
    if (point_of_marker[k] >= 0 && layout_.col(k).allFinite()) ks.push_back(k);
  std::vector<char> keep(ks.size(), 1);
  // Fit on all, then on those within 2 tau, then count those within tau.
  for (int round = 0; round < 3; ++round) {
    std::vector<Eigen::Vector3d> ref, pts;
    for (std::size_t i = 0; i < ks.size(); ++i)
      if (keep[i]) {
        ref.push_back(layout_.col(ks[i]));
        pts.push_back(points[ColourIndex(ks[i])][point_of_marker[ks[i]]].x);
      }
    double residual = 0;
    const Eigen::Matrix4d t = SimilarityFit(ref, pts, &residual);
    if (!(residual < kInf)) return fit;  // the previous round's fit, if any
    fit.transform = t;
    fit.ok = true;
    const double tau = (round == 0 ? 2.0 : 1.0) * 0.15 * layout_radius_ * t.topLeftCorner<3, 3>().col(0).norm();
    fit.inliers = 0;
    fit.tolerance_m = tau;
    for (std::size_t i = 0; i < ks.size(); ++i) {
      const int k = ks[i];
      const double d = (points[ColourIndex(k)][point_of_marker[k]].x - fit.Place(layout_.col(k))).norm();
      keep[i] = d <= tau;
      fit.inliers += keep[i];
    }
  }
  return fit;
}

std::vector<int> ColourMarkerTracker::SwappedIdentities(const std::vector<std::vector<Point>>& points,
                                                        const std::vector<int>& point_of_marker,
                                                        const LayoutFit& fit) const {
  std::vector<int> exchanged;
  if (!fit.ok) return exchanged;
  const int m = static_cast<int>(marker_colour_.size());
  for (std::size_t c = 0; c < colours_.size(); ++c) {
    std::vector<int> ks;
    for (int k = 0; k < m; ++k)
      if (ColourIndex(k) == static_cast<int>(c) && point_of_marker[k] >= 0 && layout_.col(k).allFinite())
        ks.push_back(k);
    if (ks.size() < 2) continue;
    const int n = static_cast<int>(ks.size());
    // cost[i][j]: marker ks[i]'s place in the layout to the point of marker ks[j].
    std::vector<std::vector<double>> cost(n, std::vector<double>(n));
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        cost[i][j] = (points[c][point_of_marker[ks[j]]].x - fit.Place(layout_.col(ks[i]))).norm();
    const std::vector<int> best = Assign(cost, n);
    double now = 0, after = 0;
    for (int i = 0; i < n; ++i) {
      now += cost[i][i];
      after += best[i] >= 0 ? cost[i][best[i]] : kInf;
    }
    if (!(now > 2 * fit.tolerance_m && after < 0.5 * now)) continue;
    if (exchanged.empty()) exchanged = point_of_marker;
    for (int i = 0; i < n; ++i) exchanged[ks[i]] = point_of_marker[ks[best[i]]];
  }
  return exchanged;
}

void ColourMarkerTracker::ForgetMarker(int k) {
  last_[k] = before_last_[k] = Eigen::Vector3d::Zero();
  since_last_s_[k] = last_step_s_[k] = 0.0;
  frames_lost_[k] = 0;
  seen_once_[k] = seen_twice_[k] = false;
  snapshot_valid_[k].assign(marker_colour_.size(), false);
  for (std::vector<bool>& valid : snapshot_valid_) valid[k] = false;
}

void ColourMarkerTracker::ForgetMarkers() {
  const std::size_t m = marker_colour_.size();
  last_.assign(m, Eigen::Vector3d::Zero());
  before_last_ = last_;
  since_last_s_.assign(m, 0.0);
  last_step_s_.assign(m, 0.0);
  frames_lost_.assign(m, 0);
  seen_once_.assign(m, false);
  seen_twice_.assign(m, false);
  snapshot_.assign(m, Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(m)));
  snapshot_valid_.assign(m, std::vector<bool>(m, false));
}

std::vector<ColourMarkerTracker::Point> ColourMarkerTracker::PointsOfColour(
    const std::vector<FrameObservations>& per_camera, int colour,
    const std::vector<Prediction>& predictions) {
  const int entries = static_cast<int>(per_camera.size());
  std::vector<std::vector<Blob>> blobs(entries);
  for (int e = 0; e < entries; ++e) {
    const RigCamera& cam = rig_.camera(per_camera[e].camera);
    for (const Observation2D& o : per_camera[e].observations) {
      if (o.marker.value != colour || !o.pixel_px.allFinite()) continue;
      Blob b;
      b.px = o.pixel_px;
      b.size_px = o.size_px > 0 && std::isfinite(o.size_px) ? o.size_px : 0.0;
      if (const auto ray = cam.camera.Unproject(o.pixel_px)) {
        b.xy = ray->head<2>();
        b.ok = true;
      }
      blobs[e].push_back(b);
    }
  }
  const double gate = options_.max_pair_error_px;
  // A blob's size over a whole sphere's at x, seen from camera entry e (NaN: unknown).
  auto size_ratio = [&](int e, const Blob& b, const Eigen::Vector3d& x) {
    if (!(options_.sphere_radius_m > 0) || !(b.size_px > 0)) return kNaN;
    const RigCamera& cam = rig_.camera(per_camera[e].camera);
    const double z = (cam.cam_from_world * x).z();
    if (!(z > options_.sphere_radius_m)) return kNaN;
    return b.size_px / (cam.camera.fx() * options_.sphere_radius_m / z);
  };
  // A blob too small (or large) for a whole sphere: a sliver.
  auto sliver = [&](double ratio) {
    return ratio < options_.min_size_ratio || ratio > options_.max_size_ratio;
  };
  std::vector<Candidate> candidates;
  for (int i = 0; i < entries; ++i) {
    for (int j = i + 1; j < entries; ++j) {
      const CameraId ci = per_camera[i].camera, cj = per_camera[j].camera;
      if (ci.value == cj.value) continue;
      const std::vector<Rigid3> poses = {rig_.camera(ci).cam_from_world, rig_.camera(cj).cam_from_world};
      for (int a = 0; a < static_cast<int>(blobs[i].size()); ++a) {
        if (!blobs[i][a].ok) continue;
        for (int b = 0; b < static_cast<int>(blobs[j].size()); ++b) {
          if (!blobs[j][b].ok) continue;
          const Eigen::Vector3d x = TriangulateDlt(poses, {blobs[i][a].xy, blobs[j][b].xy});
          if (!x.allFinite()) continue;
          const double ea = ReprojectionError(rig_, ci, x, blobs[i][a].px);
          const double eb = ReprojectionError(rig_, cj, x, blobs[j][b].px);
          if (!(ea < gate && eb < gate)) continue;
          const double ratio_a = size_ratio(i, blobs[i][a], x), ratio_b = size_ratio(j, blobs[j][b], x);
          const bool sliver_a = sliver(ratio_a), sliver_b = sliver(ratio_b);
          if (sliver_a && sliver_b) {  // two slivers: a fringe or a ghost
            ++stats_.slivers;
            continue;
          }
          Candidate c;
          c.size_ratio_of_entry.assign(entries, kNaN);
          c.size_ratio_of_entry[i] = ratio_a;
          c.size_ratio_of_entry[j] = ratio_b;
          c.blob_of_entry.assign(entries, -1);
          c.blob_of_entry[i] = a;
          c.blob_of_entry[j] = b;
          c.views = 2;
          c.error_px = ea + eb;
          for (int k = 0; k < entries; ++k) {
            if (k == i || k == j) continue;
            int best = -1;
            double best_e = gate;
            for (int d = 0; d < static_cast<int>(blobs[k].size()); ++d) {
              const double e = ReprojectionError(rig_, per_camera[k].camera, x, blobs[k][d].px);
              if (e < best_e) {
                best_e = e;
                best = d;
              }
            }
            if (best >= 0) {
              c.blob_of_entry[k] = best;
              c.size_ratio_of_entry[k] = size_ratio(k, blobs[k][best], x);
              ++c.views;
              c.error_px += best_e;
            }
          }
          for (const Prediction& p : predictions) {
            const double d = (x - p.x).norm();
            if (p.colour != colour || !p.tracked || !(d < p.gate_m)) continue;
            c.in_gate = true;
            c.prediction_distance = std::min(c.prediction_distance, d);
          }
          for (int e = 0; e < entries; ++e)
            c.whole_views += c.blob_of_entry[e] >= 0 && !sliver(c.size_ratio_of_entry[e]);
          // A pair with a sliver only continues a tracked marker: it labels no marker anew.
          if ((sliver_a || sliver_b) && !c.in_gate) {
            ++stats_.slivers;
            continue;
          }
          candidates.push_back(std::move(c));
        }
      }
    }
  }
  stats_.candidates += static_cast<long>(candidates.size());
  // Most views first; then a point where a tracked marker is expected before one that is not;
  // then the one with more whole (not sliver) views: a sliver far off its sphere's centre makes
  // a point of its own with one whole view, which a tracker that follows it keeps near its
  // prediction; then the nearest to its prediction (with two cameras, same-coloured markers
  // near each other's epipolar lines make ghost points, whose reprojection error can be as low).
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    if (a.views != b.views) return a.views > b.views;
    if (a.in_gate != b.in_gate) return a.in_gate;
    if (a.whole_views != b.whole_views) return a.whole_views > b.whole_views;
    if (a.in_gate && a.prediction_distance != b.prediction_distance)
      return a.prediction_distance < b.prediction_distance;
    return a.error_px / a.views < b.error_px / b.views;
  });
  std::vector<std::set<int>> used(entries);
  std::vector<Point> points;
  for (const Candidate& c : candidates) {
    bool free = true;
    for (int e = 0; e < entries && free; ++e)
      if (c.blob_of_entry[e] >= 0 && used[e].count(c.blob_of_entry[e])) free = false;
    if (!free) continue;
    // Slivers take no part when two or more whole views remain (they stay used: they are
    // this sphere's).
    std::vector<PointView> views;
    for (int e = 0; e < entries; ++e) {
      if (c.blob_of_entry[e] < 0) continue;
      if (c.whole_views >= 2 && sliver(c.size_ratio_of_entry[e])) {
        ++stats_.slivers;
        continue;
      }
      const double ratio = c.size_ratio_of_entry[e];
      const double sigma =
          std::isfinite(ratio) && ratio < options_.whole_size_ratio
              ? 1.0 + options_.partial_sigma_per_tenth * (options_.whole_size_ratio - ratio) / 0.1
              : 1.0;
      views.push_back({per_camera[e].camera, blobs[e][c.blob_of_entry[e]].px, sigma});
    }
    TriangulationResult r = TriangulatePoint(rig_, views, options_.triangulation);
    if (!r.ok()) continue;
    for (int e = 0; e < entries; ++e)
      if (c.blob_of_entry[e] >= 0) used[e].insert(c.blob_of_entry[e]);
    points.push_back({r.x_in_world_m, std::move(r)});
  }
  stats_.points += static_cast<long>(points.size());
  return points;
}

bool ColourMarkerTracker::EnoughToLabel(const std::vector<std::vector<Point>>& points_by_colour) const {
  const int m = static_cast<int>(marker_colour_.size());
  const int needed = std::max(4, static_cast<int>(std::ceil(options_.min_start_fraction * m)));
  std::vector<int> markers_of_colour(colours_.size(), 0);
  for (int k = 0; k < m; ++k) ++markers_of_colour[ColourIndex(k)];
  int available = 0;
  for (std::size_t c = 0; c < colours_.size(); ++c)
    available += std::min<int>(markers_of_colour[c], static_cast<int>(points_by_colour[c].size()));
  return available >= needed;
}

bool ColourMarkerTracker::Start(const std::vector<std::vector<Point>>& points_by_colour,
                                std::vector<int>* point_of_marker) {
  const int m = static_cast<int>(marker_colour_.size());
  const int num_colours = static_cast<int>(colours_.size());
  std::vector<std::vector<int>> markers_of(num_colours);
  for (int k = 0; k < m; ++k)
    markers_of[ColourIndex(k)].push_back(k);
  if (!EnoughToLabel(points_by_colour)) return false;
  // A relabelling (step 7) keeps the first labelling's figures in stats_.
  const bool first = stats_.start_frame < 0;

  if (layout_.cols() == 0) {
    // Unique colours (checked by the constructor): one point per colour, or wait.
    for (int c = 0; c < num_colours; ++c)
      if (points_by_colour[c].size() > 1) return false;
    for (int c = 0; c < num_colours; ++c)
      if (points_by_colour[c].size() == 1) (*point_of_marker)[markers_of[c][0]] = 0;
    if (first) stats_.start_frame = frame_;
    return true;
  }

  // Hypotheses from three anchor markers spread over the layout (farthest-point order): each
  // choice of their points gives a similarity transform layout -> world; every marker then
  // takes the nearest free point of its colour (optimal per colour), and transform and
  // labelling are refined three times. The labelling with the lowest residual wins if the
  // best different labelling is start_margin times worse.
  std::vector<int> anchors;
  {
    std::vector<int> usable;
    for (int k = 0; k < m; ++k) {
      const int c = ColourIndex(k);
      if (layout_.col(k).allFinite() && !points_by_colour[c].empty()) usable.push_back(k);
    }
    if (usable.size() < 4) return false;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (int k : usable) centre += layout_.col(k);
    centre /= static_cast<double>(usable.size());
    std::vector<double> nearest(usable.size(), kInf);
    Eigen::Vector3d from = centre;
    for (int a = 0; a < 5 && a < static_cast<int>(usable.size()); ++a) {
      int far = -1;
      double far_d = -1;
      for (std::size_t i = 0; i < usable.size(); ++i) {
        nearest[i] = std::min(nearest[i], (layout_.col(usable[i]) - from).norm());
        if (nearest[i] > far_d) {
          far_d = nearest[i];
          far = static_cast<int>(i);
        }
      }
      anchors.push_back(usable[far]);
      from = layout_.col(usable[far]);
      nearest[far] = -1;
    }
  }
  // Labelling for a transform: per colour, the optimal assignment of its markers to its points.
  auto label = [&](const Eigen::Matrix4d& t, std::vector<int>* labelling) {
    labelling->assign(m, -1);
    for (int c = 0; c < num_colours; ++c) {
      std::vector<std::vector<double>> cost(markers_of[c].size(), std::vector<double>(points_by_colour[c].size(), kInf));
      for (std::size_t i = 0; i < markers_of[c].size(); ++i) {
        const int k = markers_of[c][i];
        if (!layout_.col(k).allFinite()) continue;
        const Eigen::Vector3d x = t.topLeftCorner<3, 3>() * layout_.col(k) + t.topRightCorner<3, 1>();
        for (std::size_t p = 0; p < points_by_colour[c].size(); ++p) cost[i][p] = (points_by_colour[c][p].x - x).norm();
      }
      const std::vector<int> a = Assign(cost, static_cast<int>(points_by_colour[c].size()));
      for (std::size_t i = 0; i < markers_of[c].size(); ++i) (*labelling)[markers_of[c][i]] = a[i];
    }
  };
  auto fit = [&](const std::vector<int>& labelling, double* residual) {
    return FitLayoutToAll(points_by_colour, labelling, residual);
  };
  // Inliers of a transform: markers within tau of where it puts them, tau = 15 % of the
  // layout's RMS radius (in the transform's scale); the others (limbs in another pose, ghost
  // points, hidden markers) stay unlabelled and are labelled later.
  auto keep_inliers = [&](const Eigen::Matrix4d& t, std::vector<int>* labelling) {
    const double tau = 0.15 * layout_radius_ * t.topLeftCorner<3, 3>().col(0).norm();
    int count = 0;
    for (int k = 0; k < m; ++k) {
      if ((*labelling)[k] < 0) continue;
      const Eigen::Vector3d x = t.topLeftCorner<3, 3>() * layout_.col(k) + t.topRightCorner<3, 1>();
      if ((points_by_colour[ColourIndex(k)][(*labelling)[k]].x - x).norm() > tau) (*labelling)[k] = -1;
      else ++count;
    }
    return count;
  };
  // Score: more inliers, then a lower residual.
  struct Score {
    int count = -1;
    double residual = kInf;
    bool Better(const Score& o) const { return count > o.count || (count == o.count && residual < o.residual); }
  };
  Score best, second;
  std::vector<int> best_labelling;
  const int needed_inliers = std::max(4, (m + 1) / 2);
  const int na = static_cast<int>(anchors.size());
  for (int i = 0; i < na; ++i)
    for (int j = i + 1; j < na; ++j)
      for (int l = j + 1; l < na; ++l) {
        const int ka = anchors[i], kb = anchors[j], kc = anchors[l];
        const auto& pa = points_by_colour[ColourIndex(ka)];
        const auto& pb = points_by_colour[ColourIndex(kb)];
        const auto& pc = points_by_colour[ColourIndex(kc)];
        for (std::size_t qa = 0; qa < pa.size(); ++qa)
          for (std::size_t qb = 0; qb < pb.size(); ++qb)
            for (std::size_t qc = 0; qc < pc.size(); ++qc) {
              if ((&pa == &pb && qa == qb) || (&pa == &pc && qa == qc) || (&pb == &pc && qb == qc)) continue;
              Eigen::Matrix3d a, b;
              a << layout_.col(ka), layout_.col(kb), layout_.col(kc);
              b << pa[qa].x, pb[qb].x, pc[qc].x;
              Eigen::Matrix4d t = Eigen::umeyama(a, b, true);
              if (!t.allFinite()) continue;
              std::vector<int> labelling;
              Score score;
              for (int iteration = 0; iteration < 4; ++iteration) {
                label(t, &labelling);
                if (keep_inliers(t, &labelling) < 4) break;
                t = fit(labelling, &score.residual);
              }
              label(t, &labelling);
              score.count = keep_inliers(t, &labelling);
              if (score.count < needed_inliers) continue;
              fit(labelling, &score.residual);
              if (!(score.residual < kInf) || labelling == best_labelling) continue;
              if (score.Better(best)) {
                if (!best_labelling.empty()) second = best;
                best = score;
                best_labelling = labelling;
              } else if (score.Better(second)) {
                second = score;
              }
            }
      }
  if (best_labelling.empty()) return false;
  // Ambiguous: another labelling with as many inliers fits about as well.
  if (second.count == best.count && !(second.residual >= options_.start_margin * best.residual))
    return false;
  *point_of_marker = best_labelling;
  const double second_residual = second.count == best.count ? second.residual : kInf;
  if (first) {
    stats_.start_frame = frame_;
    stats_.start_residual_m = best.residual;
    stats_.start_inliers = best.count;
    stats_.start_second_residual_m = second_residual < kInf ? second_residual : 0.0;
  }
  return true;
}

void ColourMarkerTracker::LabelLateMarkers(const std::vector<std::vector<Point>>& points,
                                           const std::vector<Prediction>& predictions,
                                           std::vector<int>* point_of_marker) const {
  // Markers never labelled (hidden at the start) or lost for longer than the prediction
  // lasts: predicted by the motion of their neighbours. A lost marker: the rigid transform
  // that takes its (up to 6) nearest markers from the frame where it was last seen to this
  // frame, applied to its last position. A never-seen one: the layout, fitted to this frame's
  // labelled markers (a similarity). The nearest free point of its colour within max_gate_m is
  // taken if no other free point of that colour is within twice its distance, and if no other
  // unlabelled marker of its colour is expected nearer that point (two markers of one colour
  // hidden at once: the first one looked for must not take the other's point).
  const int m = static_cast<int>(marker_colour_.size());
  auto taken = [&](int c, int p) {
    for (int j = 0; j < m; ++j)
      if (ColourIndex(j) == c && (*point_of_marker)[j] == p) return true;
    return false;
  };
  auto current = [&](int j) { return points[ColourIndex(j)][(*point_of_marker)[j]].x; };
  // The layout fitted to all the markers labelled so far (a similarity; not the robust
  // FitLayout, which placed hidden markers worse on the rendered trot), once.
  std::optional<LayoutFit> layout_fit;
  auto from_layout = [&](int k) -> std::optional<Eigen::Vector3d> {
    if (layout_.cols() == 0 || !layout_.col(k).allFinite()) return std::nullopt;
    if (!layout_fit) {
      layout_fit = LayoutFit();
      double residual = kInf;
      layout_fit->transform = FitLayoutToAll(points, *point_of_marker, &residual);
      layout_fit->ok = residual < kInf;
    }
    if (!layout_fit->ok) return std::nullopt;
    return layout_fit->Place(layout_.col(k));
  };
  // A lost marker where its nearest markers (at the time it was last seen, labelled in both
  // frames) moved it.
  auto from_neighbours = [&](int k) -> std::optional<Eigen::Vector3d> {
    std::vector<std::pair<double, int>> near;
    for (int j = 0; j < m; ++j)
      if (j != k && snapshot_valid_[k][j] && (*point_of_marker)[j] >= 0)
        near.emplace_back((snapshot_[k].col(j) - last_[k]).norm(), j);
    if (near.size() < 3) return std::nullopt;
    std::sort(near.begin(), near.end());
    near.resize(std::min<std::size_t>(near.size(), 6));
    Eigen::Matrix3Xd a(3, near.size()), b(3, near.size());
    for (std::size_t i = 0; i < near.size(); ++i) {
      a.col(i) = snapshot_[k].col(near[i].second);
      b.col(i) = current(near[i].second);
    }
    const Eigen::Matrix4d t = Eigen::umeyama(a, b, false);
    return Eigen::Vector3d(t.topLeftCorner<3, 3>() * last_[k] + t.topRightCorner<3, 1>());
  };
  auto lost = [&](int k) { return seen_once_[k] && frames_lost_[k] >= options_.max_prediction_frames; };
  // Where every unlabelled marker is expected now (first guess), before any is labelled late.
  std::vector<std::optional<Eigen::Vector3d>> expected(m);
  for (int k = 0; k < m; ++k) {
    if ((*point_of_marker)[k] >= 0) continue;
    if (lost(k)) expected[k] = from_neighbours(k);
    else if (seen_once_[k] && predictions[k].gate_m > 0) expected[k] = predictions[k].x;
    if (!expected[k] && (!seen_once_[k] || lost(k))) expected[k] = from_layout(k);
  }
  auto take_nearest = [&](int k, const Eigen::Vector3d& x) {
    const int c = ColourIndex(k);
    int found = -1;
    double d1 = kInf, d2 = kInf;
    for (std::size_t p = 0; p < points[c].size(); ++p) {
      if (taken(c, static_cast<int>(p))) continue;
      const double d = (points[c][p].x - x).norm();
      if (d < d1) {
        d2 = d1;
        d1 = d;
        found = static_cast<int>(p);
      } else if (d < d2) {
        d2 = d;
      }
    }
    if (found < 0 || !(d1 < options_.max_gate_m) || d2 < 2.0 * d1) return;
    const Prediction& p = predictions[k];
    if (p.moving && (points[c][found].x - p.moving_x).norm() > p.reach_m)
      return;  // not where its motion can have taken it
    for (int j = 0; j < m; ++j)
      if (j != k && ColourIndex(j) == c && (*point_of_marker)[j] < 0 && expected[j] &&
          (points[c][found].x - *expected[j]).norm() < d1)
        return;  // another marker of this colour is expected nearer
    (*point_of_marker)[k] = found;
  };
  for (int k = 0; k < m; ++k) {
    if ((*point_of_marker)[k] >= 0) continue;
    if (seen_once_[k] && !lost(k)) continue;
    if (lost(k)) {
      if (const auto x = from_neighbours(k)) take_nearest(k, *x);
      // Not found there (its neighbours then may be limbs that moved otherwise): where the
      // layout, fitted to this frame, puts it, as for a marker never seen.
      if ((*point_of_marker)[k] >= 0 || layout_.cols() == 0) continue;
    }
    if (layout_.cols() == 0) {
      // Unique colours: a never-seen marker takes its colour's only point.
      const int c = ColourIndex(k);
      if (points[c].size() == 1 && !taken(c, 0)) (*point_of_marker)[k] = 0;
      continue;
    }
    if (const auto x = from_layout(k)) take_nearest(k, *x);
  }
}

int ColourMarkerTracker::ColourIndex(int marker) const { return colour_index_[marker]; }

void ColourMarkerTracker::Remember(int k, const Eigen::Vector3d& x, double elapsed) {
  if (seen_once_[k]) {
    before_last_[k] = last_[k];
    last_step_s_[k] = elapsed;
    seen_twice_[k] = true;
  }
  last_[k] = x;
  seen_once_[k] = true;
  since_last_s_[k] = 0.0;
  frames_lost_[k] = 0;
}

void ColourMarkerTracker::Snapshot(const std::vector<int>& seen_now, const Eigen::Matrix3Xd& positions) {
  // Each marker seen now keeps where every marker seen now was (for LabelLateMarkers).
  const int m = static_cast<int>(marker_colour_.size());
  for (int k : seen_now) {
    snapshot_valid_[k].assign(m, false);
    for (int j : seen_now) {
      snapshot_[k].col(j) = positions.col(j);
      snapshot_valid_[k][j] = true;
    }
  }
}

void ColourMarkerTracker::Seed(const MarkerFrame& markers, double dt_s) {
  const int m = static_cast<int>(marker_colour_.size());
  MESHSTEER_CHECK(markers.positions_m.cols() == m && static_cast<int>(markers.valid.size()) == m);
  std::vector<int> seen_now;
  for (int k = 0; k < m; ++k) {
    const double elapsed = since_last_s_[k] + dt_s;
    if (!markers.valid[k] || !markers.positions_m.col(k).allFinite()) {
      since_last_s_[k] = elapsed;
      ++frames_lost_[k];
      continue;
    }
    Remember(k, markers.positions_m.col(k), elapsed);
    seen_now.push_back(k);
  }
  Snapshot(seen_now, markers.positions_m);
  started_ = true;
  ++frame_;
}

std::vector<FrameTriangulation> ColourMarkerTracker::TrackBackward(
    const std::vector<std::vector<FrameObservations>>& frames,
    const std::vector<FrameTriangulation>& tracked, double dt_s) const {
  const long start = stats_.start_frame;
  if (!started_ || start < 0) return {};
  if (static_cast<long>(frames.size()) < start || static_cast<long>(tracked.size()) <= start)
    ThrowInputError("colour tracker", "",
                    "the backward pass needs the detections of the frames before the labelled "
                    "frame " + std::to_string(start) + " and the tracked labelled frame");
  const int m = static_cast<int>(marker_colour_.size());
  auto count = [&](long f) {
    return static_cast<int>(std::count(tracked[f].markers.valid.begin(), tracked[f].markers.valid.end(), true));
  };
  // The labelled frame may lack markers the forward pass found a few frames later (outliers of
  // the layout fit, hidden ones): the pass starts from the frame with the most markers within
  // kBackwardLookAhead frames of it (the last such: the longest reach back for markers found late), and adds, in the frames from the labelled
  // one to that one, what the forward pass left missing.
  const long last = std::min<long>({start + kBackwardLookAhead, static_cast<long>(tracked.size()) - 1,
                                    static_cast<long>(frames.size()) - 1});
  long from = start;
  for (long f = start + 1; f <= last; ++f)
    if (count(f) >= count(from)) from = f;
  if (from == 0) return {};
  ColourMarkerTracker back(rig_, marker_colour_, layout_, options_);
  // Seeded by that frame and the (up to) two after it, latest first: the constant-velocity
  // prediction then runs backwards in time.
  const long last_seed = std::min<long>(from + 2, static_cast<long>(tracked.size()) - 1);
  for (long f = last_seed; f >= from; --f) back.Seed(tracked[f].markers, dt_s);
  std::vector<FrameTriangulation> out(from);
  for (long f = from - 1; f >= 0; --f) {
    out[f] = back.Track(frames[f], dt_s);
    if (f < start) continue;
    // Merged: the forward pass's markers, and the backward pass's where it had none, unless
    // that point is one the forward pass gave to another marker of its colour.
    FrameTriangulation merged = tracked[f];
    for (int k = 0; k < m; ++k) {
      if (merged.markers.valid[k] || !out[f].markers.valid[k]) continue;
      bool used = false;
      for (int j = 0; j < m && !used; ++j)
        used = merged.markers.valid[j] && marker_colour_[j] == marker_colour_[k] &&
               (merged.markers.positions_m.col(j) - out[f].markers.positions_m.col(k)).norm() < 1e-6;
      if (used) continue;
      merged.markers.positions_m.col(k) = out[f].markers.positions_m.col(k);
      merged.markers.valid[k] = true;
      merged.markers.quality[k] = out[f].markers.quality[k];
      merged.points[k] = out[f].points[k];
    }
    out[f] = std::move(merged);
  }
  return out;
}

FrameTriangulation ColourMarkerTracker::Track(const std::vector<FrameObservations>& per_camera,
                                              double dt_s) {
  if (!(dt_s > 0) || !std::isfinite(dt_s)) ThrowInputError("colour tracker", "", "dt must be > 0");
  for (const FrameObservations& f : per_camera)
    if (f.camera.value < 0 || f.camera.value >= rig_.num_cameras())
      ThrowInputError("colour tracker", "",
                      "camera index " + std::to_string(f.camera.value) + " outside the rig");
  const int m = static_cast<int>(marker_colour_.size());
  const int num_colours = static_cast<int>(colours_.size());
  // Where the tracked markers are expected, and how far they may be from there.
  std::vector<Prediction> predictions(m);
  for (int k = 0; k < m; ++k) {
    Prediction& p = predictions[k];
    p.colour = marker_colour_[k];
    if (!started_ || !seen_once_[k]) continue;  // gate 0: nothing expected
    const double elapsed = since_last_s_[k] + dt_s;
    p.reach_m = options_.min_gate_m + 0.5 * options_.max_acceleration_m_s2 * elapsed * elapsed;
    p.moving = seen_twice_[k] && last_step_s_[k] > 0;
    if (p.moving) p.moving_x = last_[k] + (last_[k] - before_last_[k]) / last_step_s_[k] * elapsed;
    p.x = p.moving && frames_lost_[k] <= options_.max_prediction_frames ? p.moving_x : last_[k];
    p.gate_m = std::clamp(options_.max_speed_m_s * elapsed, options_.min_gate_m, options_.max_gate_m);
    // Missed in the frame before: its velocity bounds where it can be, as in step 5 (a point
    // beyond is a ghost, blobs of other markers of its colour whose rays happen to meet).
    if (p.moving && frames_lost_[k] >= 1) p.gate_m = std::min(p.gate_m, p.reach_m);
    p.tracked = frames_lost_[k] < options_.max_prediction_frames;
  }
  std::vector<std::vector<Point>> points(num_colours);
  long total_points = 0;
  for (int c = 0; c < num_colours; ++c) {
    points[c] = PointsOfColour(per_camera, colours_[c], predictions);
    total_points += static_cast<long>(points[c].size());
  }
  // point_of_marker[k]: index into points[colour of k], or -1.
  std::vector<int> point_of_marker(m, -1);
  // Step 4, or step 7 after the first labelling.
  if (!started_) {
    started_ = Start(points, &point_of_marker);
  } else {
    for (int c = 0; c < num_colours; ++c) {
      std::vector<int> ks;
      for (int k = 0; k < m; ++k)
        if (marker_colour_[k] == colours_[c]) ks.push_back(k);
      std::vector<std::vector<double>> cost(ks.size(), std::vector<double>(points[c].size(), kInf));
      for (std::size_t i = 0; i < ks.size(); ++i) {
        const int k = ks[i];
        // Never labelled, or lost beyond the prediction: LabelLateMarkers looks for them.
        if (!seen_once_[k] || frames_lost_[k] >= options_.max_prediction_frames) continue;
        for (std::size_t p = 0; p < points[c].size(); ++p) {
          const double d = (points[c][p].x - predictions[k].x).norm();
          if (d < predictions[k].gate_m) cost[i][p] = d;
        }
      }
      const std::vector<int> a = Assign(cost, static_cast<int>(points[c].size()));
      for (std::size_t i = 0; i < ks.size(); ++i) point_of_marker[ks[i]] = a[i];
    }
    const std::vector<int> before_late = point_of_marker;  // -1: none yet, or labelled late
    LabelLateMarkers(points, predictions, &point_of_marker);
    // Two markers of different colours are never at one place: a blob of one colour at the rim
    // of a sphere of another (its colour blended with what is behind it) in two cameras
    // triangulates as a point of that colour at that sphere. Of two markers whose points are
    // closer than min_separation_m, a weak one (labelled late, or farther from its prediction
    // than half its gate or than from the other's point) is missing if the other is not weak;
    // of two weak ones, the one seen by fewer cameras, or else the farther from its prediction
    // for its gate. Two well predicted markers are both kept (markers may be that close).
    auto relative_distance = [&](int k) {  // to its prediction, for its gate (late: 1)
      const Point& p = points[ColourIndex(k)][point_of_marker[k]];
      return before_late[k] >= 0 && predictions[k].gate_m > 0
                 ? (p.x - predictions[k].x).norm() / predictions[k].gate_m
                 : 1.0;
    };
    auto weak = [&](int k, double between) {
      if (before_late[k] < 0 || !(predictions[k].gate_m > 0)) return true;
      const double d = (points[ColourIndex(k)][point_of_marker[k]].x - predictions[k].x).norm();
      return d > 0.5 * predictions[k].gate_m || d > between;
    };
    for (int k = 0; k < m; ++k)
      for (int j = k + 1; j < m && point_of_marker[k] >= 0; ++j) {
        if (point_of_marker[j] < 0 || ColourIndex(j) == ColourIndex(k)) continue;
        const Point& pk = points[ColourIndex(k)][point_of_marker[k]];
        const Point& pj = points[ColourIndex(j)][point_of_marker[j]];
        const double between = (pk.x - pj.x).norm();
        if (!(between < options_.min_separation_m)) continue;
        const bool weak_k = weak(k, between), weak_j = weak(j, between);
        if (!weak_k && !weak_j) continue;
        ++stats_.separation_conflicts;
        bool drop_k = weak_k && !weak_j;
        if (weak_k && weak_j)
          drop_k = pk.result.num_views_used != pj.result.num_views_used
                       ? pk.result.num_views_used < pj.result.num_views_used
                       : relative_distance(k) > relative_distance(j);
        (drop_k ? point_of_marker[k] : point_of_marker[j]) = -1;
      }
    // Step 7: points enough for a first labelling, but few of them tracked, or tracked markers
    // that do not fit the layout (swapped identities), frame after frame.
    int tracked_now = 0;
    for (int k = 0; k < m; ++k) tracked_now += point_of_marker[k] >= 0 ? 1 : 0;
    const bool lost_most = tracked_now < std::max(2, m / 4);
    bool poor = lost_most;
    std::vector<int> exchanged;  // the identities with swapped ones exchanged (empty: none)
    if (!poor && options_.relabel_after_frames > 0 && layout_.cols() > 0 && tracked_now >= 4) {
      const LayoutFit fit = FitLayout(points, point_of_marker);
      exchanged = SwappedIdentities(points, point_of_marker, fit);
      poor = fit.inliers < std::max(4, (tracked_now + 1) / 2) || !exchanged.empty();
    }
    poor = poor && EnoughToLabel(points);
    poorly_tracked_frames_ = poor ? poorly_tracked_frames_ + 1 : 0;
    std::vector<int> fresh(m, -1);
    if (options_.relabel_after_frames > 0 && poorly_tracked_frames_ >= options_.relabel_after_frames) {
      if (!exchanged.empty()) {
        // Swapped identities within a colour: exchanged back (their histories forgotten).
        for (int k = 0; k < m; ++k)
          if (exchanged[k] != point_of_marker[k]) {
            ForgetMarker(k);
            ++stats_.exchanged;
          }
        point_of_marker = exchanged;
        poorly_tracked_frames_ = 0;
      } else if (Start(points, &fresh)) {
        // A labelling that contradicts the tracking replaces it; one that agrees with it only
        // adds the markers the tracking lacks. No clear labelling (Start refused): the tracking
        // goes on, and the next frame tries again.
        poorly_tracked_frames_ = 0;
        bool contradicts = false;
        for (int k = 0; k < m && !contradicts; ++k) {
          if (fresh[k] < 0 || fresh[k] == point_of_marker[k]) continue;
          contradicts = point_of_marker[k] >= 0;
          for (int j = 0; j < m && !contradicts; ++j)
            contradicts = j != k && ColourIndex(j) == ColourIndex(k) && point_of_marker[j] == fresh[k];
        }
        if (contradicts) {
          ForgetMarkers();
          point_of_marker = fresh;
        } else {
          for (int k = 0; k < m; ++k)
            if (point_of_marker[k] < 0 && fresh[k] >= 0) {
              ForgetMarker(k);
              point_of_marker[k] = fresh[k];
            }
        }
        if (contradicts || lost_most) ++stats_.relabelled;
      }
    }
  }

  FrameTriangulation out;
  out.markers.positions_m = Eigen::Matrix3Xd::Constant(3, m, std::numeric_limits<double>::quiet_NaN());
  out.markers.valid.assign(m, false);
  out.markers.quality.assign(m, 0.0);
  out.points.resize(m);
  long assigned = 0;
  std::vector<int> assigned_now;
  for (int k = 0; k < m; ++k) {
    const double elapsed = since_last_s_[k] + dt_s;
    const int c = ColourIndex(k);
    if (point_of_marker[k] < 0) {
      out.points[k].status = TriangulationStatus::kTooFewViews;
      since_last_s_[k] = elapsed;
      ++frames_lost_[k];
      continue;
    }
    const Point& p = points[c][point_of_marker[k]];
    out.points[k] = p.result;
    out.markers.positions_m.col(k) = p.x;
    out.markers.valid[k] = true;
    out.markers.quality[k] = p.result.rms_reprojection_px;
    ++assigned;
    Remember(k, p.x, elapsed);
    assigned_now.push_back(k);
  }
  Snapshot(assigned_now, out.markers.positions_m);
  stats_.assigned += assigned;
  stats_.unassigned += total_points - assigned;
  ++frame_;
  return out;
}

}  // namespace meshsteer::reconstruct
