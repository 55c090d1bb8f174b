#include "vision/capture/camera_sync.h"

#include <algorithm>
#include <limits>

#include "core/error.h"
#include "vision/capture/v4l2_frame_source.h"

namespace meshsteer::capture {

void TimestampMatcherOptions::Check() const {
  if (streams < 1) ThrowInputError("matcher", "", "at least one stream needed");
  if (!(tolerance_s >= 0)) ThrowInputError("matcher", "", "the tolerance must be >= 0");
  if (max_pending < 1) ThrowInputError("matcher", "", "max_pending must be >= 1");
}

TimestampMatcher::TimestampMatcher(const TimestampMatcherOptions& options)
    : options_(options),
      pending_(options.streams),
      last_(options.streams, 0.0),
      seen_(options.streams, false),
      unmatched_(options.streams, 0) {
  options_.Check();
}

void TimestampMatcher::Discard(int stream) {
  discarded_.emplace_back(stream, pending_[stream].front().second);
  pending_[stream].pop_front();
  ++unmatched_[stream];
}

void TimestampMatcher::Push(int stream, double timestamp_s, std::int64_t tag) {
  MESHSTEER_CHECK(stream >= 0 && stream < options_.streams) << "stream " << stream;
  if (seen_[stream] && timestamp_s < last_[stream]) {  // out of order: cannot be matched safely
    discarded_.emplace_back(stream, tag);
    ++unmatched_[stream];
    return;
  }
  seen_[stream] = true;
  last_[stream] = timestamp_s;
  pending_[stream].emplace_back(timestamp_s, tag);
  if (pending_[stream].size() > options_.max_pending) Discard(stream);
  Match();
}

void TimestampMatcher::Match() {
  const int n = options_.streams;
  for (;;) {
    for (int s = 0; s < n; ++s)
      if (pending_[s].empty()) return;
    double newest = -std::numeric_limits<double>::infinity();
    for (int s = 0; s < n; ++s) newest = std::max(newest, pending_[s].front().first);
    // A head more than the tolerance before another stream's head can never match that stream
    // (its later frames are later still): discard it and look again.
    bool dropped = false;
    for (int s = 0; s < n; ++s)
      if (pending_[s].front().first < newest - options_.tolerance_s) {
        Discard(s);
        dropped = true;
      }
    if (dropped) continue;
    MatchedSet set;
    double sum = 0;
    for (int s = 0; s < n; ++s) {
      set.tags.push_back(pending_[s].front().second);
      set.timestamps_s.push_back(pending_[s].front().first);
      sum += pending_[s].front().first;
      pending_[s].pop_front();
    }
    set.timestamp_s = sum / n;
    ready_.push_back(std::move(set));
    ++matched_;
  }
}

bool TimestampMatcher::Pop(MatchedSet* set) {
  if (ready_.empty()) return false;
  *set = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

void TimestampMatcher::Finish() {
  for (int s = 0; s < options_.streams; ++s)
    while (!pending_[s].empty()) Discard(s);
}

std::vector<std::pair<int, std::int64_t>> TimestampMatcher::TakeDiscarded() {
  std::vector<std::pair<int, std::int64_t>> out;
  out.swap(discarded_);
  return out;
}

std::int64_t TimestampMatcher::unmatched_total() const {
  std::int64_t t = 0;
  for (auto u : unmatched_) t += u;
  return t;
}

MultiCameraCapture::MultiCameraCapture(const MultiCameraOptions& options) {
  if (options.devices.empty()) ThrowInputError("--camera", "", "no camera given");
  double slowest_period = 0;
  for (const auto& path : options.devices) {
    auto source = OpenV4l2FrameSource(path, options.stream);
    const double rate = source->rate_hz();
    slowest_period = std::max(slowest_period, rate > 0 ? 1.0 / rate : 1.0 / 30.0);
    sources_.push_back(std::move(source));
  }
  tolerance_s_ = options.tolerance_s > 0 ? options.tolerance_s : 0.5 * slowest_period;
  TimestampMatcherOptions m;
  m.streams = static_cast<int>(options.devices.size());
  m.tolerance_s = tolerance_s_;
  m.max_pending = options.max_pending;
  matcher_ = std::make_unique<TimestampMatcher>(m);
  frames_.resize(options.devices.size());
  for (int c = 0; c < static_cast<int>(sources_.size()); ++c)
    threads_.emplace_back(&MultiCameraCapture::Run, this, c);
}

MultiCameraCapture::~MultiCameraCapture() {
  stop_ = true;
  for (auto& t : threads_) t.join();  // each Read returns within the stream timeout
}

void MultiCameraCapture::Run(int camera) {
  Frame frame;
  while (!stop_) {
    if (!sources_[camera]->Next(&frame)) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!ended_) {
        ended_ = true;
        end_ = sources_[camera]->end_message().empty() ? sources_[camera]->name() + ": stopped"
                                                       : sources_[camera]->end_message();
      }
      cv_.notify_all();
      return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    const std::int64_t tag = frame.index;
    frames_[camera][tag] = frame;
    matcher_->Push(camera, frame.timestamp_s, tag);
    for (const auto& [c, t] : matcher_->TakeDiscarded()) frames_[c].erase(t);
    cv_.notify_all();
  }
}

bool MultiCameraCapture::Next(std::vector<Frame>* frames) {
  std::unique_lock<std::mutex> lock(mutex_);
  MatchedSet set;
  cv_.wait(lock, [&] { return matcher_->Pop(&set) || ended_; });
  if (set.tags.empty()) return false;  // ended with no set ready
  frames->resize(set.tags.size());
  for (std::size_t c = 0; c < set.tags.size(); ++c) {
    auto it = frames_[c].find(set.tags[c]);
    MESHSTEER_CHECK(it != frames_[c].end());
    (*frames)[c] = std::move(it->second);
    frames_[c].erase(it);
  }
  return true;
}

std::int64_t MultiCameraCapture::unmatched(int camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return matcher_->unmatched(camera);
}

}  // namespace meshsteer::capture
