// Marker trajectories: F frames x M named markers, xyz in metres, with a validity mask.
// A missing value is missing (valid = false, position NaN), never a zero.
#ifndef MESHSTEER_CORE_MARKER_TRAJECTORIES_H_
#define MESHSTEER_CORE_MARKER_TRAJECTORIES_H_

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace meshsteer {

class MarkerTrajectories {
 public:
  MarkerTrajectories() = default;
  // All values start missing. rate_hz > 0 gives timestamps f / rate_hz; rate_hz == 0 means
  // "no uniform rate" and timestamps must be set with SetTimestamps().
  MarkerTrajectories(std::vector<std::string> names, int num_frames, double rate_hz);

  int num_frames() const { return num_frames_; }
  int num_markers() const { return static_cast<int>(names_.size()); }
  const std::vector<std::string>& names() const { return names_; }
  const std::string& name(int marker) const { return names_[marker]; }
  // Index of the marker with this exact name, or nullopt.
  std::optional<int> FindMarker(const std::string& name) const;
  void Rename(int marker, std::string name);

  // Uniform frame rate in Hz, or 0 when the frames carry their own timestamps.
  double rate_hz() const { return rate_hz_; }
  // Timestamp of frame f (0-based) in seconds; the first frame is at first_time_s().
  double timestamp_s(int frame) const;
  const std::vector<double>& timestamps_s() const { return timestamps_s_; }
  // Sets a uniform rate (timestamps become first_time_s + f / rate_hz).
  void SetRate(double rate_hz, double first_time_s = 0.0);
  // Per-frame timestamps (size num_frames, strictly increasing); rate_hz() becomes 0 unless
  // the stamps are uniform within 1e-9 s, in which case the rate is kept.
  void SetTimestamps(std::vector<double> timestamps_s);

  bool valid(int frame, int marker) const { return valid_[Index(frame, marker)] != 0; }
  // Position in metres; NaN when missing.
  Eigen::Vector3d position(int frame, int marker) const {
    return positions_m_.col(Index(frame, marker));
  }
  // Sets a valid value (all components finite; a non-finite value marks the value missing).
  void Set(int frame, int marker, const Eigen::Vector3d& position_m);
  void SetMissing(int frame, int marker);

  // 3 x M matrix of frame f, column m = marker m, metres, NaN where missing.
  Eigen::Matrix3Xd Frame(int frame) const;
  int CountValid() const;
  int CountValid(int marker) const;

  // Appends the markers of `other` (same frame count required) as new columns.
  void AppendMarkers(const MarkerTrajectories& other);
  // Frames [begin, end) as a new trajectory set.
  MarkerTrajectories SubFrames(int begin, int end) const;

  // Free-form provenance (source file, format, original units) shown by `meshsteer info`.
  std::string description;

 private:
  int Index(int frame, int marker) const;

  std::vector<std::string> names_;
  int num_frames_ = 0;
  double rate_hz_ = 0.0;
  std::vector<double> timestamps_s_;
  Eigen::Matrix3Xd positions_m_;      // 3 x (F * M), column f * M + m
  std::vector<unsigned char> valid_;  // F * M
};

// Largest absolute coordinate difference between two trajectory sets over values valid in
// both; +infinity if names, sizes or validity masks differ. For round-trip tests.
double MaxAbsDifference(const MarkerTrajectories& a, const MarkerTrajectories& b);

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_MARKER_TRAJECTORIES_H_
