#include "transfer/marker_fill.h"

#include <algorithm>
#include <string>

#include "core/error.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {

namespace {

// Every marker's other markers by layout distance, nearest first.
std::vector<std::vector<int>> NearestInLayout(const Eigen::Matrix3Xd& layout) {
  const int k_count = static_cast<int>(layout.cols());
  std::vector<std::vector<int>> near(k_count);
  for (int k = 0; k < k_count; ++k) {
    std::vector<std::pair<double, int>> d;
    for (int j = 0; j < k_count; ++j)
      if (j != k) d.emplace_back((layout.col(j) - layout.col(k)).squaredNorm(), j);
    std::sort(d.begin(), d.end());
    for (const auto& [dist, j] : d) near[k].push_back(j);
  }
  return near;
}

// Marker k, hidden in frame f, from its nearest seen frames before (-1: none) and after.
Eigen::Vector3d FillValue(const MarkerTrajectories& markers, const std::vector<int>& columns,
                          const std::vector<int>& near_k, int neighbours, int k, int f,
                          int before, int after, MarkerFillReport* rep) {
  auto valid = [&](int g, int j) { return markers.valid(g, columns[j]); };
  auto position = [&](int g, int j) { return markers.position(g, columns[j]); };
  std::vector<int> order;  // seen frames to move from, nearest first
  if (before >= 0) order.push_back(before);
  if (after >= 0) order.push_back(after);
  if (order.size() == 2 && f - order[0] > order[1] - f) std::swap(order[0], order[1]);
  for (int g : order) {
    std::vector<int> common;
    for (int j : near_k) {
      if (valid(f, j) && valid(g, j)) common.push_back(j);
      if (static_cast<int>(common.size()) == neighbours) break;
    }
    if (common.size() < 3) continue;
    RigidFitAccumulator fit;
    for (int j : common) fit.Add(position(g, j), position(f, j));
    ++rep->moved;
    return fit.Solve() * position(g, k);
  }
  ++rep->held;
  return position(order[0], k);
}

void CheckFillInput(const MarkerTrajectories& markers, const std::vector<int>& columns,
                    const std::vector<std::string>& names, const Eigen::Matrix3Xd& layout,
                    const MarkerFillOptions& options) {
  const int k_count = static_cast<int>(columns.size());
  MESHSTEER_CHECK(layout.cols() == k_count && static_cast<int>(names.size()) == k_count);
  MESHSTEER_CHECK(options.neighbours >= 3);
  for (int k = 0; k < k_count; ++k)
    if (markers.CountValid(columns[k]) == 0)
      ThrowInputError("markers", "marker '" + names[k] + "'", "no valid value in any frame");
}

}  // namespace

std::vector<Eigen::Matrix3Xd> FillMissingMarkers(const MarkerTrajectories& markers,
                                                 const std::vector<int>& columns,
                                                 const std::vector<std::string>& names,
                                                 const Eigen::Matrix3Xd& layout,
                                                 const MarkerFillOptions& options,
                                                 MarkerFillReport* report) {
  CheckFillInput(markers, columns, names, layout, options);
  const int k_count = static_cast<int>(columns.size());
  const int f_count = markers.num_frames();
  const std::vector<std::vector<int>> near = NearestInLayout(layout);
  MarkerFillReport rep;
  std::vector<Eigen::Matrix3Xd> out(f_count, Eigen::Matrix3Xd(3, k_count));
  std::vector<bool> filled_frame(f_count, false);
  for (int k = 0; k < k_count; ++k) {
    // Nearest seen frame before and after each frame.
    std::vector<int> before(f_count, -1), after(f_count, -1);
    for (int f = 0, last = -1; f < f_count; ++f) {
      if (markers.valid(f, columns[k])) last = f;
      before[f] = last;
    }
    for (int f = f_count - 1, next = -1; f >= 0; --f) {
      if (markers.valid(f, columns[k])) next = f;
      after[f] = next;
    }
    for (int f = 0; f < f_count; ++f) {
      if (markers.valid(f, columns[k])) {
        out[f].col(k) = markers.position(f, columns[k]);
        continue;
      }
      filled_frame[f] = true;
      out[f].col(k) = FillValue(markers, columns, near[k], options.neighbours, k, f, before[f],
                                after[f], &rep);
    }
  }
  for (int f = 0; f < f_count; ++f)
    if (filled_frame[f]) rep.frames.push_back(f);
  if (report) *report = rep;
  return out;
}

Eigen::Matrix3Xd FillMissingMarkersInFrame(const MarkerTrajectories& markers,
                                           const std::vector<int>& columns,
                                           const std::vector<std::string>& names,
                                           const Eigen::Matrix3Xd& layout,
                                           const MarkerFillOptions& options, int frame,
                                           MarkerFillReport* report) {
  CheckFillInput(markers, columns, names, layout, options);
  MESHSTEER_CHECK(frame >= 0 && frame < markers.num_frames());
  const int k_count = static_cast<int>(columns.size());
  const std::vector<std::vector<int>> near = NearestInLayout(layout);
  MarkerFillReport rep;
  Eigen::Matrix3Xd out(3, k_count);
  for (int k = 0; k < k_count; ++k) {
    if (markers.valid(frame, columns[k])) {
      out.col(k) = markers.position(frame, columns[k]);
      continue;
    }
    int before = frame - 1, after = frame + 1;
    while (before >= 0 && !markers.valid(before, columns[k])) --before;
    while (after < markers.num_frames() && !markers.valid(after, columns[k])) ++after;
    if (after == markers.num_frames()) after = -1;
    out.col(k) = FillValue(markers, columns, near[k], options.neighbours, k, frame, before, after,
                           &rep);
  }
  if (rep.moved + rep.held > 0) rep.frames.push_back(frame);
  if (report) *report = rep;
  return out;
}

}  // namespace meshsteer
