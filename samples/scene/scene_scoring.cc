#include "samples/scene/scene_scoring.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "calib/rig_io.h"
#include "core/error.h"
#include "core/formats/marker_io.h"
#include "core/formats/text_lines.h"
#include "samples/scene/scene_options.h"

namespace meshsteer::scene {
namespace {

namespace fs = std::filesystem;

// Per camera: for each (frame, target) the visible points (0 = centre, 1..4 = tag corners).
struct CameraTruth {
  std::map<std::pair<int, std::string>, std::map<int, Eigen::Vector2d>> visible;
};

CameraTruth ReadTruth2d(const std::string& path) {
  const std::string text = text::ReadTextFile(path);
  text::LineReader lines(text);
  std::string_view line;
  if (!lines.Next(&line) || text::Trim(line) != "frame,target,point,u,v,visible")
    ThrowInputError(path, AtLine(1), "expected the header frame,target,point,u,v,visible");
  CameraTruth truth;
  while (lines.Next(&line)) {
    if (text::IsBlank(line)) continue;
    const std::vector<std::string_view> cells = text::Split(line, ',');
    std::int64_t frame = -1, point = -1;
    double u = 0, v = 0;
    if (cells.size() != 6 || !text::ParseInt(cells[0], &frame) || frame < 0 || !text::ParseInt(cells[2], &point) ||
        point < 0 || !text::ParseDouble(cells[3], &u) || !text::ParseDouble(cells[4], &v) ||
        (cells[5] != "0" && cells[5] != "1"))
      ThrowInputError(path, AtLine(lines.line_number()),
                      "expected frame,target,point,u,v,visible, found " + text::Quote(line));
    if (cells[5] == "1")
      truth.visible[{static_cast<int>(frame), std::string(cells[1])}][static_cast<int>(point)] = Eigen::Vector2d(u, v);
  }
  return truth;
}

double ShortestSide(const std::map<int, Eigen::Vector2d>& points) {
  double side = INFINITY;
  for (int k = 1; k <= 4; ++k) {
    const auto a = points.find(k), b = points.find(k % 4 + 1);
    if (a == points.end() || b == points.end()) return 0.0;
    side = std::min(side, (a->second - b->second).norm());
  }
  return side;
}

void Accumulate(const MarkerScoreRow& r, double sse, MarkerScoreRow* total, double* total_sse) {
  total->values += r.values;
  total->wrong += r.wrong;
  total->max_mm = std::max(total->max_mm, r.max_mm);
  total->visible_2plus += r.visible_2plus;
  total->tracked_visible_2plus += r.tracked_visible_2plus;
  total->large_2plus += r.large_2plus;
  total->tracked_large_2plus += r.tracked_large_2plus;
  total->tracked_not_visible += r.tracked_not_visible;
  total->truth_values += r.truth_values;
  *total_sse += sse;
}

std::string Percent(int part, int whole) {
  if (whole == 0) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", 100.0 * part / whole);
  return buf;
}

}  // namespace

MarkerScore ScoreTrackedMarkers(const std::string& scene_dir, const MarkerTrajectories& pred,
                                const MarkerScoreOptions& options) {
  const fs::path dir(scene_dir);
  const std::string truth_path = (dir / "markers.csv").string();
  if (!fs::exists(truth_path)) ThrowInputError(truth_path, "", "not found: is this a creature scene of meshsteer synth?");
  MarkerReadOptions read;
  read.rate_hz = 30.0;  // only used when the file has no time column
  const MarkerTrajectories truth = ReadMarkers(truth_path, read);
  if (pred.num_frames() > truth.num_frames())
    ThrowInputError("", "", "the prediction has " + std::to_string(pred.num_frames()) + " frames, the scene " +
                                std::to_string(truth.num_frames()));
  // truth2d/NAME.csv per camera: the rig's names, else cam0, cam1, ... as far as they go.
  std::vector<CameraTruth> cameras;
  const fs::path truth2d = dir / "truth2d";
  if (fs::is_directory(truth2d) && !fs::is_empty(truth2d)) {  // (scenes of before 2026-12-18 have it empty without truth2d)
    std::vector<std::string> names;
    if (fs::exists(dir / "rig.yaml")) {
      for (const RigCamera& c : ReadRig((dir / "rig.yaml").string()).cameras) names.push_back(c.name);
    } else {
      for (int c = 0; fs::exists(truth2d / ("cam" + std::to_string(c) + ".csv")); ++c)
        names.push_back("cam" + std::to_string(c));
    }
    for (const std::string& name : names) cameras.push_back(ReadTruth2d((truth2d / (name + ".csv")).string()));
    if (cameras.size() < 2)
      ThrowInputError(truth2d.string(), "", "needs the 2D truth of two cameras at least (found " +
                                                std::to_string(cameras.size()) + " cameras)");
  }
  MarkerScore score;
  if (fs::exists(dir / "scene.yaml")) {
    const SceneOptions o = ReadSceneFile((dir / "scene.yaml").string());
    if (o.effects.timestamp_jitter_s > 0 || o.effects.drop_probability > 0 || o.effects.max_start_offset_s > 0)
      score.warning = "the scene has timestamp jitter, start offsets or dropped frames (scene.yaml): its video "
                      "frames are not markers.csv frames, so these scores are approximate";
  }
  score.num_frames = pred.num_frames();
  score.num_cameras = static_cast<int>(cameras.size());
  score.total.name = "all";
  double total_sse = 0.0;
  std::vector<double> errors;
  for (int m = 0; m < pred.num_markers(); ++m) {
    const std::optional<int> t = truth.FindMarker(pred.name(m));
    if (!t) ThrowInputError(truth_path, "", "has no marker '" + pred.name(m) + "' (a marker of the prediction)");
    MarkerScoreRow r;
    r.name = pred.name(m);
    double sse = 0.0;
    for (int f = 0; f < pred.num_frames(); ++f) {
      int seen = 0, large = 0;
      for (const CameraTruth& cam : cameras) {
        const auto it = cam.visible.find({f, r.name});
        if (it == cam.visible.end() || !it->second.count(0)) continue;
        ++seen;
        if (ShortestSide(it->second) >= options.min_side_px) ++large;
      }
      const bool tracked = pred.valid(f, m);
      r.truth_values += truth.valid(f, *t);
      r.visible_2plus += seen >= 2;
      r.tracked_visible_2plus += seen >= 2 && tracked;
      r.large_2plus += large >= 2;
      r.tracked_large_2plus += large >= 2 && tracked;
      if (!tracked) continue;
      if (!cameras.empty()) r.tracked_not_visible += seen < 2;  // (unknown without truth2d)
      if (!truth.valid(f, *t)) continue;
      const double e = 1000.0 * (pred.position(f, m) - truth.position(f, *t)).norm();
      ++r.values;
      r.wrong += e > options.wrong_mm;
      r.max_mm = std::max(r.max_mm, e);
      sse += e * e;
      errors.push_back(e);
    }
    r.rms_mm = r.values ? std::sqrt(sse / r.values) : 0.0;
    Accumulate(r, sse, &score.total, &total_sse);
    score.markers.push_back(r);
  }
  score.total.rms_mm = score.total.values ? std::sqrt(total_sse / score.total.values) : 0.0;
  if (!errors.empty()) {
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    score.median_mm = errors[errors.size() / 2];
  }
  return score;
}

std::string FormatMarkerScore(const MarkerScore& score, const MarkerScoreOptions& options) {
  std::ostringstream out;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%d frames, %d cameras; wrong = farther than %g mm; large = tag views with a "
                "shortest side >= %g px\n", score.num_frames, score.num_cameras, options.wrong_mm, options.min_side_px);
  out << buf;
  if (score.num_cameras == 0) out << "(the scene has no truth2d/: recall against visibility is not known)\n";
  if (!score.warning.empty()) out << "warning: " << score.warning << "\n";
  out << "| marker | values | RMS mm | max mm | wrong | recall (2+ cameras) | recall (large in 2+) | values seen by < 2 |\n"
      << "|---|---|---|---|---|---|---|---|\n";
  auto row = [&](const MarkerScoreRow& r) {
    const std::string not_visible = score.num_cameras ? std::to_string(r.tracked_not_visible) : "-";
    std::snprintf(buf, sizeof buf, "| %s | %d | %.3f | %.2f | %d | %d / %d = %s | %d / %d = %s | %s |\n", r.name.c_str(),
                  r.values, r.rms_mm, r.max_mm, r.wrong, r.tracked_visible_2plus, r.visible_2plus,
                  Percent(r.tracked_visible_2plus, r.visible_2plus).c_str(), r.tracked_large_2plus, r.large_2plus,
                  Percent(r.tracked_large_2plus, r.large_2plus).c_str(), not_visible.c_str());
    out << buf;
  };
  for (const MarkerScoreRow& r : score.markers) row(r);
  row(score.total);
  std::snprintf(buf, sizeof buf, "median error %.3f mm\n", score.median_mm);
  out << buf;
  return out.str();
}

}  // namespace meshsteer::scene
