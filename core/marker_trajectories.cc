#include "core/marker_trajectories.h"

#include <cmath>
#include <limits>
#include <utility>

#include "core/error.h"

namespace meshsteer {

MarkerTrajectories::MarkerTrajectories(std::vector<std::string> names, int num_frames,
                                       double rate_hz)
    : names_(std::move(names)), num_frames_(num_frames) {
  MESHSTEER_CHECK(num_frames >= 0) << num_frames;
  MESHSTEER_CHECK(rate_hz >= 0 && std::isfinite(rate_hz)) << rate_hz;
  const Eigen::Index n = static_cast<Eigen::Index>(num_frames) * num_markers();
  positions_m_.setConstant(3, n, std::numeric_limits<double>::quiet_NaN());
  valid_.assign(static_cast<std::size_t>(n), 0);
  timestamps_s_.assign(static_cast<std::size_t>(num_frames), 0.0);
  if (rate_hz > 0) SetRate(rate_hz);
}

int MarkerTrajectories::Index(int frame, int marker) const {
  MESHSTEER_CHECK(frame >= 0 && frame < num_frames_) << "frame " << frame;
  MESHSTEER_CHECK(marker >= 0 && marker < num_markers()) << "marker " << marker;
  return frame * num_markers() + marker;
}

std::optional<int> MarkerTrajectories::FindMarker(const std::string& name) const {
  for (int m = 0; m < num_markers(); ++m) {
    if (names_[m] == name) return m;
  }
  return std::nullopt;
}

void MarkerTrajectories::Rename(int marker, std::string name) {
  MESHSTEER_CHECK(marker >= 0 && marker < num_markers()) << marker;
  names_[marker] = std::move(name);
}

double MarkerTrajectories::timestamp_s(int frame) const {
  MESHSTEER_CHECK(frame >= 0 && frame < num_frames_) << frame;
  return timestamps_s_[frame];
}

void MarkerTrajectories::SetRate(double rate_hz, double first_time_s) {
  MESHSTEER_CHECK(rate_hz > 0 && std::isfinite(rate_hz)) << rate_hz;
  rate_hz_ = rate_hz;
  for (int f = 0; f < num_frames_; ++f) timestamps_s_[f] = first_time_s + f / rate_hz;
}

void MarkerTrajectories::SetTimestamps(std::vector<double> timestamps_s) {
  MESHSTEER_CHECK(static_cast<int>(timestamps_s.size()) == num_frames_)
      << timestamps_s.size() << " vs " << num_frames_;
  for (std::size_t f = 1; f < timestamps_s.size(); ++f) {
    MESHSTEER_CHECK(timestamps_s[f] > timestamps_s[f - 1]) << "timestamps must increase";
  }
  timestamps_s_ = std::move(timestamps_s);
  rate_hz_ = 0.0;
  if (num_frames_ >= 2) {
    const double dt = (timestamps_s_.back() - timestamps_s_.front()) / (num_frames_ - 1);
    bool uniform = true;
    for (int f = 0; f < num_frames_ && uniform; ++f) {
      uniform = std::abs(timestamps_s_[f] - (timestamps_s_.front() + f * dt)) < 1e-9;
    }
    if (uniform) rate_hz_ = 1.0 / dt;
  }
}

void MarkerTrajectories::Set(int frame, int marker, const Eigen::Vector3d& position_m) {
  const int i = Index(frame, marker);
  if (!position_m.allFinite()) {
    SetMissing(frame, marker);
    return;
  }
  positions_m_.col(i) = position_m;
  valid_[i] = 1;
}

void MarkerTrajectories::SetMissing(int frame, int marker) {
  const int i = Index(frame, marker);
  positions_m_.col(i).setConstant(std::numeric_limits<double>::quiet_NaN());
  valid_[i] = 0;
}

Eigen::Matrix3Xd MarkerTrajectories::Frame(int frame) const {
  MESHSTEER_CHECK(frame >= 0 && frame < num_frames_) << frame;
  return positions_m_.middleCols(static_cast<Eigen::Index>(frame) * num_markers(), num_markers());
}

int MarkerTrajectories::CountValid() const {
  int n = 0;
  for (unsigned char v : valid_) n += v;
  return n;
}

int MarkerTrajectories::CountValid(int marker) const {
  int n = 0;
  for (int f = 0; f < num_frames_; ++f) n += valid(f, marker);
  return n;
}

void MarkerTrajectories::AppendMarkers(const MarkerTrajectories& other) {
  MESHSTEER_CHECK(other.num_frames_ == num_frames_) << other.num_frames_ << " vs " << num_frames_;
  MarkerTrajectories merged = *this;
  merged.names_.insert(merged.names_.end(), other.names_.begin(), other.names_.end());
  const int m_all = merged.num_markers();
  merged.positions_m_.setConstant(3, static_cast<Eigen::Index>(num_frames_) * m_all,
                                  std::numeric_limits<double>::quiet_NaN());
  merged.valid_.assign(static_cast<std::size_t>(num_frames_) * m_all, 0);
  for (int f = 0; f < num_frames_; ++f) {
    for (int m = 0; m < num_markers(); ++m) {
      if (valid(f, m)) merged.Set(f, m, position(f, m));
    }
    for (int m = 0; m < other.num_markers(); ++m) {
      if (other.valid(f, m)) merged.Set(f, num_markers() + m, other.position(f, m));
    }
  }
  *this = std::move(merged);
}

MarkerTrajectories MarkerTrajectories::SubFrames(int begin, int end) const {
  MESHSTEER_CHECK(0 <= begin && begin <= end && end <= num_frames_) << begin << ".." << end;
  MarkerTrajectories sub(names_, end - begin, 0.0);
  sub.description = description;
  for (int f = begin; f < end; ++f) {
    for (int m = 0; m < num_markers(); ++m) {
      if (valid(f, m)) sub.Set(f - begin, m, position(f, m));
    }
  }
  if (end > begin) {
    if (rate_hz_ > 0) {
      sub.SetRate(rate_hz_, timestamps_s_[begin]);
    } else {
      sub.SetTimestamps(std::vector<double>(timestamps_s_.begin() + begin,
                                            timestamps_s_.begin() + end));
    }
  }
  return sub;
}

double MaxAbsDifference(const MarkerTrajectories& a, const MarkerTrajectories& b) {
  const double inf = std::numeric_limits<double>::infinity();
  if (a.names() != b.names() || a.num_frames() != b.num_frames()) return inf;
  double d = 0.0;
  for (int f = 0; f < a.num_frames(); ++f) {
    for (int m = 0; m < a.num_markers(); ++m) {
      if (a.valid(f, m) != b.valid(f, m)) return inf;
      if (a.valid(f, m)) d = std::max(d, (a.position(f, m) - b.position(f, m)).cwiseAbs().maxCoeff());
    }
  }
  return d;
}

}  // namespace meshsteer
