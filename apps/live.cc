// meshsteer live: cameras -> markers -> mesh in real time (issue 7).
//
//   meshsteer live --rig rig.yaml --markers markers.yaml --model horse.msm
//                  --camera /dev/video0 --camera /dev/video2 [--camera ...]
//   meshsteer live ... --camera take/cam0.avi --camera take/cam1.avi --realtime [--loop]
//
// One thread per camera reads and detects its frames (vision/frontend) in lock step with the
// main thread: the main thread asks every camera for frame k (video files with --realtime are
// released at their frame rate, like a camera; behind real time the newest frame due is taken
// and the skipped ones are counted; devices give their next frame), and while the cameras work
// on the next frame it triangulates frame k, fills hidden markers from their neighbours' motion
// over a short causal window (transfer/marker_fill.h), synthesises the mesh frame and hands it
// to the view (apps/live_view.h: a page on localhost, three.js). Latency is measured from a
// frame's arrival (its release time for --realtime files, the dequeue for devices) to the
// synthesised mesh, and by the page to the mesh on screen.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "apps/live_view.h"
#include "calib/rig_io.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/formats/marker_io.h"
#include "transfer/marker_fill.h"
#include "transfer/model.h"
#include "transfer/rigid_fit.h"
#include "vision/capture/frame_source.h"
#include "vision/capture/v4l2_frame_source.h"
#include "vision/frontend/marker_frontend.h"

#ifndef MESHSTEER_DEFAULT_THREE_DIR
#define MESHSTEER_DEFAULT_THREE_DIR ""
#endif

namespace meshsteer {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_interrupted{false};
extern "C" void OnInterrupt(int) { g_interrupted = true; }

double UnixMs(Clock::time_point t) {
  const auto now_steady = Clock::now();
  const auto now_system = std::chrono::system_clock::now();
  const double system_ms =
      std::chrono::duration<double, std::milli>(now_system.time_since_epoch()).count();
  return system_ms - std::chrono::duration<double, std::milli>(now_steady - t).count();
}

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// One camera frame after detection.
struct CameraResult {
  std::int64_t seq = 0;           // this camera's frame counter (over loops)
  double timestamp_s = 0.0;       // on the common clock (files: the video's, over loops)
  Clock::time_point arrival;
  FrameObservations observations;
  double read_ms = 0.0;    // arrival -> the frame decoded (files with --realtime: reading and decoding)
  double detect_ms = 0.0;
  double done_ms = 0.0;    // arrival -> detections ready
};

// One camera's thread. Lock step: the main thread asks every camera for frame `requested`
// (files: that frame of the take, released at its time with --realtime; devices: the next frame
// the device delivers), each camera thread reads and detects it, and the main thread combines
// the results while the cameras work on the next one.
struct CameraThread {
  std::string path;
  std::unique_ptr<capture::FrameSource> source;
  bool device = false;
  double rate_hz = 30.0;
  // Guarded by Shared::mutex.
  std::int64_t requested = -1;     // frame asked for
  Clock::time_point release;       // when it is due (--realtime files)
  std::int64_t done = -1;          // frame whose result is in `result`
  CameraResult result;
  bool has_result = false;         // the source delivered that frame
  bool ended = false;
  std::string end_message;
  // Camera thread only (read after join).
  std::int64_t next_index = 0;     // files: the next frame the source will give (over loops)
  std::int64_t frames = 0;         // frames read
  std::int64_t dropped = 0;        // read but never detected (behind real time)
  int loops = 0;
  std::thread thread;
};

struct Shared {
  std::mutex mutex;
  std::condition_variable cv;
  std::atomic<bool> stop{false};
};

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double x = p * (v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(x);
  const double w = x - i;
  return i + 1 < v.size() ? (1 - w) * v[i] + w * v[i + 1] : v[i];
}

// The camera's latest image, downscaled, with its detections: green circles and names.
std::vector<std::uint8_t> CameraJpeg(const capture::Frame& frame, const FrameObservations& obs,
                                     const reconstruct::TrackingSpec& spec) {
  cv::Mat image(frame.height, frame.width, frame.channels == 1 ? CV_8UC1 : CV_8UC3,
                const_cast<std::uint8_t*>(frame.pixels.data()));
  const double scale = std::min(1.0, 480.0 / std::max(1, frame.width));
  cv::Mat small;
  cv::resize(image, small, cv::Size(), scale, scale, cv::INTER_AREA);
  if (small.channels() == 1) cv::cvtColor(small, small, cv::COLOR_GRAY2BGR);
  for (const Observation2D& o : obs.observations) {
    const cv::Point p(static_cast<int>(std::lround(o.pixel_px.x() * scale)),
                      static_cast<int>(std::lround(o.pixel_px.y() * scale)));
    cv::circle(small, p, 5, cv::Scalar(40, 255, 40), 1, cv::LINE_AA);
    const int m = o.marker.value;
    if (m >= 0 && m < static_cast<int>(spec.markers.size()))
      cv::putText(small, spec.markers[m].name, p + cv::Point(6, -4), cv::FONT_HERSHEY_SIMPLEX, 0.33,
                  cv::Scalar(40, 255, 40), 1, cv::LINE_AA);
  }
  cv::putText(small, std::to_string(obs.observations.size()) + " markers", cv::Point(6, 16),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  std::vector<std::uint8_t> jpeg;
  cv::imencode(".jpg", small, jpeg, {cv::IMWRITE_JPEG_QUALITY, 80});
  return jpeg;
}

// Hidden markers for synthesis, causally: the last `window` frames (model marker order, mesh
// space) go through FillMissingMarkersInFrame for the newest, whose nearest seen frame is then
// always in the past; a marker not seen in the window is held at its last value.
class LiveFill {
 public:
  LiveFill(const Model& model, int window) : window_(window) {
    const int m = model.spec.num_markers();
    layout_.resize(3, m);
    for (int k = 0; k < m; ++k) layout_.col(k) = model.rest.col(model.spec.vertices[k]);
    names_ = model.spec.names;
    last_ = Eigen::Matrix3Xd::Constant(3, m, NAN);
    for (int k = 0; k < m; ++k) columns_.push_back(k);
  }
  // A marker never seen yet starts where the rest layout, fitted rigidly to the markers of this
  // frame, puts it (at least 3 seen); until then there is no mesh (false, `missing` lists them).
  bool Fill(const Eigen::Matrix3Xd& frame, const std::vector<bool>& valid, Eigen::Matrix3Xd* out,
            std::string* missing, long* filled) {
    const int m = static_cast<int>(valid.size());
    frames_.push_back(frame);
    valid_.push_back(valid);
    while (static_cast<int>(frames_.size()) > window_) {
      frames_.pop_front();
      valid_.pop_front();
    }
    missing->clear();
    std::vector<int> seen;
    for (int k = 0; k < m; ++k) {
      if (valid[k]) {
        last_.col(k) = frame.col(k);
        seen.push_back(k);
      }
      if (!std::isfinite(last_(0, k))) *missing += (missing->empty() ? "" : ", ") + names_[k];
    }
    if (!missing->empty()) {
      if (seen.size() < 3) return false;
      const Rigid3 frame_from_rest = FitRigid(layout_, frame, seen);
      for (int k = 0; k < m; ++k)
        if (!std::isfinite(last_(0, k))) last_.col(k) = frame_from_rest * Eigen::Vector3d(layout_.col(k));
    }
    MarkerTrajectories w(names_, static_cast<int>(frames_.size()), 30.0);
    for (int f = 0; f < w.num_frames(); ++f)
      for (int k = 0; k < m; ++k)
        if (valid_[f][k]) w.Set(f, k, frames_[f].col(k));
    for (int k = 0; k < m; ++k) {
      bool seen = false;
      for (int f = 0; f < w.num_frames() && !seen; ++f) seen = w.valid(f, k);
      if (!seen) w.Set(0, k, last_.col(k));  // held
    }
    MarkerFillReport report;
    *out = FillMissingMarkersInFrame(w, columns_, names_, layout_, MarkerFillOptions(),
                                     w.num_frames() - 1, &report);
    *filled = 0;
    for (int k = 0; k < m; ++k) *filled += valid[k] ? 0 : 1;
    return true;
  }

 private:
  int window_;
  Eigen::Matrix3Xd layout_, last_;
  std::vector<std::string> names_;
  std::vector<int> columns_;
  std::deque<Eigen::Matrix3Xd> frames_;
  std::deque<std::vector<bool>> valid_;
};

void ReadCamera(int c, CameraThread* cam, Shared* shared, frontend::MarkerFrontEnd* fe,
                LiveView* view, const LiveOptions& options) {
  Clock::time_point last_image;
  std::int64_t handled = -1;
  try {
    for (;;) {
      std::int64_t want;
      Clock::time_point release;
      {
        std::unique_lock<std::mutex> lock(shared->mutex);
        shared->cv.wait(lock, [&] { return shared->stop || cam->requested > handled; });
        if (shared->stop) break;
        want = cam->requested;
        release = cam->release;
      }
      if (options.realtime && !cam->device) std::this_thread::sleep_until(release);
      // Files: read up to frame `want` (frames the back end had no time for are dropped).
      capture::Frame frame;
      bool got = false;
      while (!got) {
        if (!cam->source->Next(&frame)) {
          const bool looping = options.loop && !cam->device &&
                               cam->source->end_message().empty() && cam->next_index > 0;
          if (looping) {
            cam->source = capture::OpenFrameSource(cam->path);
            ++cam->loops;
            continue;
          }
          std::lock_guard<std::mutex> lock(shared->mutex);
          cam->ended = true;
          cam->end_message = cam->source->end_message();
          break;
        }
        ++cam->frames;
        const std::int64_t index = cam->next_index++;
        if (!cam->device && index < want) {
          ++cam->dropped;
          continue;
        }
        got = true;
      }
      CameraResult result;
      if (got) {
        result.arrival = options.realtime && !cam->device ? release : Clock::now();
        // Files: the frame's place in the take is the common clock (the cameras' files are of
        // one take; container timestamps of some AVIs repeat). Devices: the kernel's.
        result.timestamp_s = cam->device ? frame.timestamp_s : want / cam->rate_hz;
        result.seq = want;
        result.read_ms = Ms(Clock::now() - result.arrival);
        const frontend::CameraFrameResult& r = fe->Detect(c, frame.view(), want, result.timestamp_s);
        result.observations = r.observations;
        result.detect_ms = r.detect_ms;
        result.done_ms = Ms(Clock::now() - result.arrival);
        if (view && view->WantsCameraImage(c) &&
            Clock::now() - last_image > std::chrono::milliseconds(200)) {
          view->PublishCameraImage(c, CameraJpeg(frame, r.observations, fe->spec()));
          last_image = Clock::now();
        }
      }
      handled = want;
      {
        std::lock_guard<std::mutex> lock(shared->mutex);
        cam->result = std::move(result);
        cam->has_result = got;
        cam->done = want;
      }
      shared->cv.notify_all();
      if (!got) break;
    }
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(shared->mutex);
    cam->ended = true;
    cam->end_message = e.what();
    cam->done = cam->requested;
    cam->has_result = false;
  }
  shared->cv.notify_all();
}

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

}  // namespace

int RunLive(const LiveOptions& options, std::ostream& out) {
  if (options.rig.empty()) ThrowInputError("", "", "live needs --rig RIG.yaml");
  if (options.markers.empty()) ThrowInputError("", "", "live needs --markers SPEC.yaml");
  if (options.model.empty()) ThrowInputError("", "", "live needs --model MODEL.msm");
  if (options.full_search_slices > 1 && (!options.tracking_mode || options.background_full_searches))
    ThrowInputError("", "--full-search-slices",
                    options.tracking_mode
                        ? "slices the blocking full searches; --background-full-searches has none"
                        : "slices the full searches between tracking windows; --no-tracking-windows "
                          "searches every frame whole");
  if (options.cameras.size() < 2)
    ThrowInputError("", "--camera",
                    "live needs at least 2 cameras (--camera /dev/video0 --camera /dev/video2 "
                    "... or video files), found " +
                        std::to_string(options.cameras.size()));
  if (options.seconds < 0) ThrowInputError("", "--seconds", "must be >= 0 (0 = until the end)");
  if (options.max_frames < 0) ThrowInputError("", "--max-frames", "must be >= 0 (0 = all)");
  if (!(options.marker_scale > 0)) ThrowInputError("", "--marker-scale", "must be > 0");
  std::optional<MarkerFormat> markers_format;
  if (!options.markers_out.empty()) {
    markers_format = MarkerFormatFromPath(options.markers_out);
    if (!markers_format || !CanWriteMarkerFormat(*markers_format))
      ThrowInputError(options.markers_out, "--markers-out", "expected a name ending in .c3d, .trc or .csv");
    RefuseToOverwrite(options.markers_out, options.force);
  }
  if (!options.stats_out.empty()) RefuseToOverwrite(options.stats_out, options.force);

  const CameraRig rig = ReadRig(options.rig);
  const reconstruct::TrackingSpec spec = reconstruct::ReadTrackingSpec(options.markers);
  const Model model = LoadModel(options.model);
  CheckModelAgainstSpec(model, options.model, spec, options.markers);
  CheckCamerasMatchRig(rig, options.rig, options.cameras);
  const int num_cameras = static_cast<int>(options.cameras.size());
  const Eigen::Matrix3d axes = ParseMarkerAxes(options.marker_axes, "--marker-axes");

  // Sources: sizes must match the rig; files must be of one take (rate and length).
  std::vector<CameraThread> cams(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    CameraThread& cam = cams[c];
    cam.path = options.cameras[c];
    cam.device = capture::IsV4l2DevicePath(cam.path);
    if (cam.device && options.exposure_ms > 0) {
      capture::V4l2StreamOptions stream;
      stream.exposure_ms = options.exposure_ms;
      stream.Check();
      auto v4l2 = capture::OpenV4l2FrameSource(cam.path, stream);
      for (const capture::V4l2LockResult& l : v4l2->locks())
        if (l.what == "exposure_time") out << cam.path << ": exposure time: " << l.message << "\n";
      cam.source = std::move(v4l2);
    } else {
      cam.source = capture::OpenFrameSource(cam.path);
    }
    if (const std::string why = frontend::SizeMismatch(rig, c, cam.source->width(),
                                                       cam.source->height(), options.rig);
        !why.empty())
      ThrowInputError(cam.path, "", why);
    cam.rate_hz = cam.source->rate_hz() > 0 ? cam.source->rate_hz() : 30.0;
  }
  {
    std::vector<const capture::FrameSource*> sources;
    for (const CameraThread& cam : cams) sources.push_back(cam.source.get());
    CheckOneTake(options.cameras, sources);
  }
  const double rate_hz = cams[0].rate_hz;

  // Model marker k <- tracked marker spec_of_model[k].
  const int num_model_markers = model.spec.num_markers();
  std::vector<int> spec_of_model(num_model_markers, -1);
  for (int k = 0; k < num_model_markers; ++k)
    for (int m = 0; m < static_cast<int>(spec.markers.size()); ++m)
      if (spec.markers[m].name == model.spec.names[k]) spec_of_model[k] = m;

  frontend::FrontEndOptions fe_options;
  fe_options.decimate = options.decimate;
  fe_options.tracking_mode = options.tracking_mode;
  fe_options.full_search_interval = options.full_search_interval;
  fe_options.full_search_on_loss = options.full_search_on_loss;
  fe_options.stagger_full_searches = options.stagger_full_searches;
  fe_options.background_full_search = options.background_full_searches;
  fe_options.full_search_slices =
      options.full_search_slices > 0
          ? options.full_search_slices
          : (options.tracking_mode && !options.background_full_searches ? 3 : 1);
  frontend::MarkerFrontEnd fe(
      rig, spec,
      spec.spheres() ? ReferenceLayout(options.reference.empty() ? options.model : options.reference,
                                       spec, options.markers)
                     : Eigen::Matrix3Xd(),
      fe_options);

  std::unique_ptr<LiveView> view;
  if (!options.no_view) {
    LiveViewOptions v;
    v.host = options.host;
    v.port = options.port;
    v.three_dir = !options.three_dir.empty() ? options.three_dir
                  : std::getenv("MESHSTEER_THREE_DIR") ? std::getenv("MESHSTEER_THREE_DIR")
                                                       : MESHSTEER_DEFAULT_THREE_DIR;
    for (const RigCamera& c : rig.cameras) v.camera_names.push_back(c.name);
    v.title = fs::path(options.model).filename().string() + " steered by " +
              std::to_string(num_cameras) + " cameras";
    v.up = model.up;
    view = std::make_unique<LiveView>(v, model.topology, model.num_vertices);
    out << "view: " << view->url() << "\n";
    if (!view->has_three())
      out << "warning: three.js not found in '" << v.three_dir
          << "': the page cannot draw the mesh; give --three DIR (npm's three package, build/), "
             "or run .ci/setup, which installs it\n";
    out.flush();
  }

  const bool use_positions = options.use_marker_positions < 0 ? model.markers_in_mesh_space
                                                              : options.use_marker_positions > 0;
  std::vector<std::string> names;
  for (const reconstruct::TrackedMarker& m : spec.markers) names.push_back(m.name);
  std::vector<MarkerFrame> recorded;  // --markers-out only

  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  g_interrupted = false;
  Shared shared;
  for (int c = 0; c < num_cameras; ++c)
    cams[c].thread =
        std::thread(ReadCamera, c, &cams[c], &shared, &fe, view.get(), std::cref(options));
  const Clock::time_point start = Clock::now() + std::chrono::milliseconds(20);
  const bool paced = options.realtime;
  auto release_of = [&](std::int64_t k) {
    return start + std::chrono::duration_cast<Clock::duration>(
                       std::chrono::duration<double>(static_cast<double>(k) / rate_hz));
  };

  LiveFill fill(model, 30);
  SynthesisState state;
  std::vector<double> latency_ms, marker_latency_ms, read_ms, detect_ms, ready_ms, reconstruct_ms,
      synth_ms, spread_ms;
  std::int64_t sets = 0, meshes = 0, waiting_sets = 0, filled_values = 0, tracked_values = 0;
  std::int64_t skipped_sets = 0;
  Clock::time_point first_mesh, last_mesh, last_report = Clock::now(), last_stats;
  std::string waiting_for;
  double last_timestamp = NAN;
  std::string stop_reason = "the sources ended";

  auto process = [&](std::vector<CameraResult>& results) {
    std::vector<FrameObservations> per_camera;
    Clock::time_point arrival = Clock::time_point::max();
    double t_min = INFINITY, t_max = -INFINITY, ready = 0.0;
    for (CameraResult& r : results) {
      per_camera.push_back(std::move(r.observations));
      arrival = std::min(arrival, r.arrival);
      read_ms.push_back(r.read_ms);
      detect_ms.push_back(r.detect_ms);
      ready = std::max(ready, r.done_ms);
      t_min = std::min(t_min, r.timestamp_s);
      t_max = std::max(t_max, r.timestamp_s);
    }
    spread_ms.push_back(1000.0 * (t_max - t_min));
    ready_ms.push_back(ready);
    const double t = 0.5 * (t_min + t_max);
    const double dt = std::isfinite(last_timestamp) && t > last_timestamp ? t - last_timestamp
                                                                          : 1.0 / rate_hz;
    last_timestamp = t;
    const Clock::time_point t0 = Clock::now();
    const reconstruct::FrameTriangulation ft = fe.Reconstruct(per_camera, dt);
    const Clock::time_point t1 = Clock::now();
    reconstruct_ms.push_back(Ms(t1 - t0));
    marker_latency_ms.push_back(Ms(t1 - arrival));
    ++sets;
    if (markers_format) recorded.push_back(ft.markers);
    Eigen::Matrix3Xd frame = Eigen::Matrix3Xd::Constant(3, num_model_markers, NAN);
    std::vector<bool> valid(num_model_markers, false);
    for (int k = 0; k < num_model_markers; ++k) {
      const int m = spec_of_model[k];
      if (m < 0 || !ft.markers.valid[m]) continue;
      frame.col(k) = options.marker_scale * (axes * ft.markers.positions_m.col(m));
      valid[k] = true;
      ++tracked_values;
    }
    Eigen::Matrix3Xd filled;
    long filled_now = 0;
    if (!fill.Fill(frame, valid, &filled, &waiting_for, &filled_now)) {
      ++waiting_sets;
      return;
    }
    filled_values += filled_now;
    const Eigen::Matrix3Xd vertices =
        model.SynthesizeFrame(model.synthesis, use_positions, filled, nullptr, &state);
    const Clock::time_point t2 = Clock::now();
    synth_ms.push_back(Ms(t2 - t1));
    latency_ms.push_back(Ms(t2 - arrival));
    if (meshes == 0) first_mesh = t2;
    last_mesh = t2;
    ++meshes;
    if (view) view->PublishMesh(vertices, sets - 1, UnixMs(arrival), latency_ms.back());
  };
  auto stats_json = [&]() {
    std::ostringstream s;
    const double span = meshes > 1 ? std::chrono::duration<double>(last_mesh - first_mesh).count() : 0;
    s << "{\"sets\":" << sets << ",\"meshes\":" << meshes << ",\"waiting_sets\":" << waiting_sets
      << ",\"mesh_fps\":" << JsonNumber(span > 0 ? (meshes - 1) / span : NAN)
      << ",\"latency_ms\":{\"median\":" << JsonNumber(Percentile(latency_ms, 0.5))
      << ",\"p95\":" << JsonNumber(Percentile(latency_ms, 0.95))
      << ",\"max\":" << JsonNumber(Percentile(latency_ms, 1.0)) << "}"
      << ",\"marker_latency_ms\":{\"median\":" << JsonNumber(Percentile(marker_latency_ms, 0.5))
      << ",\"p95\":" << JsonNumber(Percentile(marker_latency_ms, 0.95)) << "}"
      << ",\"stage_median_ms\":{\"detect\":" << JsonNumber(Percentile(detect_ms, 0.5))
      << ",\"reconstruct\":" << JsonNumber(Percentile(reconstruct_ms, 0.5))
      << ",\"synthesis\":" << JsonNumber(Percentile(synth_ms, 0.5)) << "}"
      << ",\"camera_spread_ms_max\":" << JsonNumber(Percentile(spread_ms, 1.0))
      << ",\"skipped_sets\":" << skipped_sets
      << ",\"tracked_values\":" << tracked_values << ",\"filled_values\":" << filled_values
      << ",\"cameras\":[";
    for (int c = 0; c < num_cameras; ++c)
      s << (c ? "," : "") << "{\"name\":\"" << rig.cameras[c].name << "\",\"frames\":"
        << cams[c].frames << ",\"dropped\":" << cams[c].dropped
        << "}";
    s << "]";
    if (view) {
      const DisplayStats d = view->display_stats();
      s << ",\"display\":{\"frames_shown\":" << d.frames_shown
        << ",\"last_frame_shown\":" << d.last_frame_shown
        << ",\"latency_ms_median\":" << JsonNumber(Percentile(d.latency_ms, 0.5))
        << ",\"latency_ms_p95\":" << JsonNumber(Percentile(d.latency_ms, 0.95)) << "}";
    }
    s << "}";
    return s.str();
  };

  const Clock::time_point deadline =
      options.seconds > 0 ? start + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(options.seconds))
                          : Clock::time_point::max();
  // Lock step with one frame of overlap: while the main thread combines frame k, the cameras
  // already read and detect frame k + 1 (or, behind real time, the newest frame due).
  auto request = [&](std::int64_t k) {
    {
      std::lock_guard<std::mutex> lock(shared.mutex);
      for (CameraThread& cam : cams) {
        cam.requested = k;
        cam.release = release_of(k);
      }
    }
    shared.cv.notify_all();
  };
  std::int64_t k = 0;
  request(k);
  bool finished = false;
  while (!finished) {
    std::vector<CameraResult> results;
    bool ended = false;
    {
      std::unique_lock<std::mutex> lock(shared.mutex);
      shared.cv.wait(lock, [&] {
        for (const CameraThread& cam : cams)
          if (cam.done < k && !cam.ended) return false;
        return true;
      });
      for (CameraThread& cam : cams) {
        if (cam.done == k && cam.has_result) results.push_back(std::move(cam.result));
        ended = ended || cam.ended;
      }
    }
    const Clock::time_point now = Clock::now();
    if (ended) {
      finished = true;
    } else {
      // The next frame: the one after k, or (behind real time) the newest one due by now.
      std::int64_t next = k + 1;
      if (paced) {
        const std::int64_t due = static_cast<std::int64_t>(
            std::floor(std::chrono::duration<double>(now - start).count() * rate_hz));
        if (due > next) {
          skipped_sets += due - next;
          next = due;
        }
      }
      if (options.max_frames > 0 && sets + 1 >= options.max_frames) {
        finished = true;
        stop_reason = "--max-frames " + std::to_string(options.max_frames);
      } else {
        request(next);
      }
      k = next;
    }
    if (static_cast<int>(results.size()) == num_cameras) process(results);
    if (g_interrupted) {
      finished = true;
      stop_reason = "interrupted";
    }
    if (Clock::now() >= deadline) {
      finished = true;
      stop_reason = "--seconds " + JsonNumber(options.seconds);
    }
    // The figures sort every latency so far: published twice a second, not once a frame.
    if (view && Clock::now() - last_stats > std::chrono::milliseconds(500)) {
      last_stats = Clock::now();
      view->PublishStats(stats_json());
    }
    if (Clock::now() - last_report > std::chrono::seconds(5)) {
      last_report = Clock::now();
      const std::size_t recent = std::min<std::size_t>(latency_ms.size(), 150);
      out << "live: " << sets << " frames, " << meshes << " meshes, latency median "
          << JsonNumber(Percentile(
                 std::vector<double>(latency_ms.end() - recent, latency_ms.end()), 0.5))
          << " ms (last " << recent << " meshes)\n";
      out.flush();
    }
  }
  shared.stop = true;
  shared.cv.notify_all();
  for (CameraThread& cam : cams)
    if (cam.thread.joinable()) cam.thread.join();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  // Everything tracked so far is kept.
  if (markers_format) {
    MarkerTrajectories trajectories(names, static_cast<int>(recorded.size()), rate_hz);
    for (int f = 0; f < static_cast<int>(recorded.size()); ++f)
      for (int m = 0; m < static_cast<int>(names.size()); ++m)
        if (recorded[f].valid[m]) trajectories.Set(f, m, recorded[f].positions_m.col(m));
    trajectories.description = "meshsteer live: " + std::to_string(num_cameras) + " cameras, rig " + options.rig;
    WriteMarkers(options.markers_out, trajectories, markers_format);
  }
  if (view && options.linger_seconds > 0) {
    out << "serving the last mesh for " << options.linger_seconds << " s more\n";
    out.flush();
    const Clock::time_point until =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(options.linger_seconds));
    while (Clock::now() < until && !g_interrupted) {
      view->PublishStats(stats_json());
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  const std::string json = stats_json();
  if (!options.stats_out.empty()) {
    AtomicOutputFile file(options.stats_out);
    file.stream() << json << "\n";
    file.Commit();
  }

  // Report.
  const double span = meshes > 1 ? std::chrono::duration<double>(last_mesh - first_mesh).count() : 0;
  char line[256];
  out << "stopped: " << stop_reason << "\n";
  std::snprintf(line, sizeof(line),
                "live: %lld frame sets, %lld meshes at %.1f frames/s (input %.1f frames/s per "
                "camera%s)\n",
                static_cast<long long>(sets), static_cast<long long>(meshes),
                span > 0 ? (meshes - 1) / span : 0.0, rate_hz,
                options.realtime ? ", played in real time" : ", as fast as possible");
  out << line;
  std::snprintf(line, sizeof(line),
                "latency frame arrival -> mesh: median %.1f ms, p95 %.1f ms, max %.1f ms\n",
                Percentile(latency_ms, 0.5), Percentile(latency_ms, 0.95),
                Percentile(latency_ms, 1.0));
  out << line;
  std::snprintf(line, sizeof(line),
                "latency frame arrival -> 3D markers: median %.1f ms, p95 %.1f ms\n",
                Percentile(marker_latency_ms, 0.5), Percentile(marker_latency_ms, 0.95));
  out << line;
  std::snprintf(line, sizeof(line),
                "stages (median): reading %.1f ms and detection %.1f ms per camera frame, every "
                "camera's detections %.1f ms after arrival, triangulation %.2f ms, "
                "synthesis %.1f ms; cameras' frames at most %.1f ms apart\n",
                Percentile(read_ms, 0.5), Percentile(detect_ms, 0.5), Percentile(ready_ms, 0.5),
                Percentile(reconstruct_ms, 0.5),
                Percentile(synth_ms, 0.5), Percentile(spread_ms, 1.0));
  out << line;
  if (skipped_sets > 0)
    out << skipped_sets << " frames skipped: the pipeline fell behind real time and went on "
                           "with the newest frame due\n";
  out << "camera   frames  dropped  full searches\n";
  for (int c = 0; c < num_cameras; ++c) {
    std::snprintf(line, sizeof(line), "%-8s %6lld  %7lld  %13lld\n", rig.cameras[c].name.c_str(),
                  static_cast<long long>(cams[c].frames), static_cast<long long>(cams[c].dropped),
                  static_cast<long long>(fe.counts(c).full_searches));
    out << line;
  }
  out << "markers: " << tracked_values << " values tracked, " << filled_values
      << " filled from their neighbours for synthesis";
  if (waiting_sets > 0) out << "; " << waiting_sets << " frames without a mesh (markers not yet seen)";
  if (const reconstruct::ColourMarkerTracker* ct = fe.colour_tracker(); ct && ct->stats().relabelled > 0)
    out << "; colour identities lost and labelled afresh " << ct->stats().relabelled << " times";
  if (const reconstruct::ColourMarkerTracker* ct = fe.colour_tracker(); ct && ct->stats().exchanged > 0)
    out << "; " << ct->stats().exchanged << " swapped colour identities put right";
  out << "\n";
  if (view) {
    const DisplayStats d = view->display_stats();
    std::snprintf(line, sizeof(line),
                  "view: %lld frames shown, latency frame arrival -> screen median %.1f ms, p95 "
                  "%.1f ms\n",
                  static_cast<long long>(d.frames_shown), Percentile(d.latency_ms, 0.5),
                  Percentile(d.latency_ms, 0.95));
    out << line;
  }
  for (int c = 0; c < num_cameras; ++c)
    if (!cams[c].end_message.empty())
      out << "warning: " << rig.cameras[c].name << " (" << cams[c].path
          << ") stopped after " << cams[c].frames << " frames: " << cams[c].end_message << "\n";
  if (meshes == 0 && !waiting_for.empty())
    out << "warning: no mesh was made: these markers were never seen by 2 cameras: " << waiting_for << "\n";
  if (markers_format)
    out << "wrote " << options.markers_out << ": " << recorded.size() << " frames\n";
  if (!options.stats_out.empty()) out << "wrote " << options.stats_out << "\n";
  return 0;
}

}  // namespace meshsteer
