#include "transfer/marker_fill.h"

#include <algorithm>
#include <string>

#include "core/error.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {

std::vector<Eigen::Matrix3Xd> FillMissingMarkers(const MarkerTrajectories& markers,
                                                 const std::vector<int>& columns,
                                                 const std::vector<std::string>& names,
                                                 const Eigen::Matrix3Xd& layout,
                                                 const MarkerFillOptions& options,
                                                 MarkerFillReport* report) {
  const int k_count = static_cast<int>(columns.size());
  const int f_count = markers.num_frames();
  MESHSTEER_CHECK(layout.cols() == k_count && static_cast<int>(names.size()) == k_count);
  MESHSTEER_CHECK(options.neighbours >= 3);
  MarkerFillReport rep;
  auto valid = [&](int f, int k) { return markers.valid(f, columns[k]); };
  auto position = [&](int f, int k) { return markers.position(f, columns[k]); };

  // Neighbours of each marker by layout distance.
  std::vector<std::vector<int>> near(k_count);
  for (int k = 0; k < k_count; ++k) {
    std::vector<std::pair<double, int>> d;
    for (int j = 0; j < k_count; ++j)
      if (j != k) d.emplace_back((layout.col(j) - layout.col(k)).squaredNorm(), j);
    std::sort(d.begin(), d.end());
    for (const auto& [dist, j] : d) near[k].push_back(j);
  }

  std::vector<Eigen::Matrix3Xd> out(f_count, Eigen::Matrix3Xd(3, k_count));
  std::vector<bool> filled_frame(f_count, false);
  for (int k = 0; k < k_count; ++k) {
    if (markers.CountValid(columns[k]) == 0)
      ThrowInputError("markers", "marker '" + names[k] + "'", "no valid value in any frame");
    // Nearest seen frame before and after each frame.
    std::vector<int> before(f_count, -1), after(f_count, -1);
    for (int f = 0, last = -1; f < f_count; ++f) {
      if (valid(f, k)) last = f;
      before[f] = last;
    }
    for (int f = f_count - 1, next = -1; f >= 0; --f) {
      if (valid(f, k)) next = f;
      after[f] = next;
    }
    for (int f = 0; f < f_count; ++f) {
      if (valid(f, k)) {
        out[f].col(k) = position(f, k);
        continue;
      }
      filled_frame[f] = true;
      std::vector<int> order;  // seen frames to move from, nearest first
      if (before[f] >= 0) order.push_back(before[f]);
      if (after[f] >= 0) order.push_back(after[f]);
      if (order.size() == 2 && f - order[0] > order[1] - f) std::swap(order[0], order[1]);
      bool moved = false;
      for (int g : order) {
        std::vector<int> common;
        for (int j : near[k]) {
          if (valid(f, j) && valid(g, j)) common.push_back(j);
          if (static_cast<int>(common.size()) == options.neighbours) break;
        }
        if (common.size() < 3) continue;
        RigidFitAccumulator fit;
        for (int j : common) fit.Add(position(g, j), position(f, j));
        out[f].col(k) = fit.Solve() * position(g, k);
        moved = true;
        break;
      }
      if (moved) {
        ++rep.moved;
      } else {
        out[f].col(k) = position(order[0], k);
        ++rep.held;
      }
    }
  }
  for (int f = 0; f < f_count; ++f)
    if (filled_frame[f]) rep.frames.push_back(f);
  if (report) *report = rep;
  return out;
}

}  // namespace meshsteer
