// Several cameras at once (issue 6): matching frames of per-camera streams on a common clock by
// timestamp, and a live multi-camera capture (one thread per V4L2 device) built on it.
//
// TimestampMatcher: streams push (timestamp, tag) in their own time order; a set is emitted when
// every stream has a frame and all of them lie within `tolerance_s` of each other. A frame that
// can no longer match (some other stream is already more than the tolerance past it) is
// discarded and counted as unmatched. With tolerance = half a frame period and jitter below a
// quarter period, a frame matches exactly the frames of the same instant.
#ifndef MESHSTEER_VISION_CAPTURE_CAMERA_SYNC_H_
#define MESHSTEER_VISION_CAPTURE_CAMERA_SYNC_H_

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "vision/capture/frame_source.h"
#include "vision/capture/v4l2_device.h"

namespace meshsteer::capture {

struct TimestampMatcherOptions {
  int streams = 2;
  double tolerance_s = 1.0 / 60.0;  // half a period at 30 frames/s
  std::size_t max_pending = 64;     // per stream; older frames are discarded as unmatched
  void Check() const;  // InputError unless streams >= 1, tolerance >= 0, max_pending >= 1
};

struct MatchedSet {
  std::vector<std::int64_t> tags;  // one per stream
  std::vector<double> timestamps_s;
  double timestamp_s = 0.0;  // the mean
};

class TimestampMatcher {
 public:
  explicit TimestampMatcher(const TimestampMatcherOptions& options);
  // A frame of `stream`. A timestamp before that stream's previous one is discarded (unmatched).
  void Push(int stream, double timestamp_s, std::int64_t tag);
  // The oldest complete set; false if none is ready.
  bool Pop(MatchedSet* set);
  // No more frames will come: everything pending is discarded (unmatched).
  void Finish();
  // Frames discarded since the last call, as (stream, tag), so that callers can free them.
  std::vector<std::pair<int, std::int64_t>> TakeDiscarded();

  std::int64_t matched_sets() const { return matched_; }
  std::int64_t unmatched(int stream) const { return unmatched_[stream]; }
  std::int64_t unmatched_total() const;

 private:
  void Match();
  void Discard(int stream);
  TimestampMatcherOptions options_;
  std::vector<std::deque<std::pair<double, std::int64_t>>> pending_;
  std::vector<double> last_;
  std::vector<bool> seen_;
  std::deque<MatchedSet> ready_;
  std::vector<std::pair<int, std::int64_t>> discarded_;
  std::vector<std::int64_t> unmatched_;
  std::int64_t matched_ = 0;
};

struct MultiCameraOptions {
  std::vector<std::string> devices;  // /dev/videoN, one per camera
  V4l2StreamOptions stream;          // the same request for every camera
  double tolerance_s = 0.0;          // 0: half the slowest negotiated frame period
  std::size_t max_pending = 8;
};

// Live capture from several V4L2 cameras, each on its own thread; Next() hands out frame sets
// matched by the kernel's timestamps (all cameras share CLOCK_MONOTONIC).
class MultiCameraCapture {
 public:
  // Opens and starts every device (InputError naming a device that cannot be opened).
  explicit MultiCameraCapture(const MultiCameraOptions& options);
  ~MultiCameraCapture();
  MultiCameraCapture(const MultiCameraCapture&) = delete;
  MultiCameraCapture& operator=(const MultiCameraCapture&) = delete;

  // The next matched set, one BGR frame per camera in the order of options.devices; false once
  // a camera stopped (end_message() says which and where).
  bool Next(std::vector<Frame>* frames);
  const std::string& end_message() const { return end_; }
  std::int64_t unmatched(int camera) const;
  double tolerance_s() const { return tolerance_s_; }

 private:
  void Run(int camera);
  std::vector<std::unique_ptr<FrameSource>> sources_;
  std::vector<std::thread> threads_;
  std::vector<std::map<std::int64_t, Frame>> frames_;  // per camera, by tag (frame index)
  std::unique_ptr<TimestampMatcher> matcher_;
  double tolerance_s_ = 0.0;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::atomic<bool> stop_{false};
  bool ended_ = false;
  std::string end_;
};

}  // namespace meshsteer::capture

#endif  // MESHSTEER_VISION_CAPTURE_CAMERA_SYNC_H_
