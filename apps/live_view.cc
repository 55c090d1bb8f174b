#include "apps/live_view.h"

#include <httplib.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/error.h"

namespace meshsteer {

namespace fs = std::filesystem;

struct LiveView::Impl {
  LiveViewOptions options;
  httplib::Server server;
  std::thread thread;
  int port = 0;
  std::string mesh_json;

  mutable std::mutex mutex;
  std::condition_variable frame_cv;
  std::string frame_bytes;          // N x 3 float32
  std::int64_t frame = -1;
  double arrival_unix_ms = 0.0;
  double latency_ms = 0.0;
  std::vector<std::string> images;  // per camera, JPEG
  std::vector<std::chrono::steady_clock::time_point> image_asked;
  std::string stats_json = "{}";
  DisplayStats shown;
  bool stopping = false;
};

namespace {

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string JsonString(const std::string& text) {
  std::string s = "\"";
  for (char ch : text) {
    if (ch == '"' || ch == '\\') s += '\\';
    if (static_cast<unsigned char>(ch) < 0x20) continue;
    s += ch;
  }
  return s + "\"";
}

}  // namespace

LiveView::LiveView(const LiveViewOptions& options, const MeshTopology& topology, int num_vertices)
    : impl_(std::make_unique<Impl>()) {
  Impl& v = *impl_;
  v.options = options;
  v.images.resize(options.camera_names.size());
  v.image_asked.resize(options.camera_names.size());
  {
    std::ostringstream s;
    s << "{\"vertices\":" << num_vertices << ",\"title\":" << JsonString(options.title)
      << ",\"up\":[" << options.up.x() << "," << options.up.y() << "," << options.up.z() << "]"
      << ",\"three\":" << (has_three() ? "true" : "false") << ",\"cameras\":[";
    for (std::size_t c = 0; c < options.camera_names.size(); ++c)
      s << (c ? "," : "") << JsonString(options.camera_names[c]);
    s << "],\"triangles\":[";
    bool first = true;
    for (int f = 0; f < topology.num_faces(); ++f)
      for (int k = 1; k + 1 < topology.FaceSize(f); ++k) {  // fan triangulation
        s << (first ? "" : ",") << topology.FaceVertex(f, 0) << "," << topology.FaceVertex(f, k)
          << "," << topology.FaceVertex(f, k + 1);
        first = false;
      }
    s << "]}";
    v.mesh_json = s.str();
  }

  v.server.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(LiveViewPage(), "text/html; charset=utf-8");
  });
  v.server.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) {
    res.status = 204;
  });
  v.server.Get("/mesh", [&v](const httplib::Request&, httplib::Response& res) {
    res.set_content(v.mesh_json, "application/json");
  });
  v.server.Get(R"(/three/([A-Za-z0-9_.-]+\.js))",
               [&v](const httplib::Request& req, httplib::Response& res) {
                 const fs::path file = fs::path(v.options.three_dir) / req.matches[1].str();
                 if (v.options.three_dir.empty() || !fs::is_regular_file(file)) {
                   res.status = 404;
                   res.set_content("three.js not found: start meshsteer live with --three DIR "
                                   "(the build/ folder of npm's three package)",
                                   "text/plain");
                   return;
                 }
                 res.set_content(ReadFile(file), "text/javascript");
               });
  v.server.Get("/frame", [&v](const httplib::Request& req, httplib::Response& res) {
    std::int64_t after = -1;
    if (req.has_param("after")) after = std::atoll(req.get_param_value("after").c_str());
    std::unique_lock<std::mutex> lock(v.mutex);
    v.frame_cv.wait_for(lock, std::chrono::seconds(1),
                        [&] { return v.frame > after || v.stopping; });
    if (v.frame <= after) {
      res.status = 204;
      return;
    }
    res.set_header("X-Frame", std::to_string(v.frame));
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.3f", v.arrival_unix_ms);
    res.set_header("X-Arrival-Ms", buf);
    std::snprintf(buf, sizeof(buf), "%.3f", v.latency_ms);
    res.set_header("X-Latency-Ms", buf);
    res.set_header("Cache-Control", "no-store");
    res.set_content(v.frame_bytes, "application/octet-stream");
  });
  v.server.Get(R"(/camera/(\d+)\.jpg)", [&v](const httplib::Request& req, httplib::Response& res) {
    const std::size_t c = std::stoul(req.matches[1].str());
    std::lock_guard<std::mutex> lock(v.mutex);
    if (c >= v.images.size()) {
      res.status = 404;
      return;
    }
    v.image_asked[c] = std::chrono::steady_clock::now();
    if (v.images[c].empty()) {
      res.status = 204;
      return;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(v.images[c], "image/jpeg");
  });
  v.server.Get("/stats", [&v](const httplib::Request&, httplib::Response& res) {
    std::lock_guard<std::mutex> lock(v.mutex);
    res.set_header("Cache-Control", "no-store");
    res.set_content(v.stats_json, "application/json");
  });
  v.server.Post("/shown", [&v](const httplib::Request& req, httplib::Response& res) {
    if (!req.has_param("frame") || !req.has_param("latency_ms")) {
      res.status = 400;
      return;
    }
    const std::int64_t frame = std::atoll(req.get_param_value("frame").c_str());
    const double latency = std::atof(req.get_param_value("latency_ms").c_str());
    std::lock_guard<std::mutex> lock(v.mutex);
    ++v.shown.frames_shown;
    v.shown.last_frame_shown = frame;
    if (v.shown.latency_ms.size() < 100000 && std::isfinite(latency) && latency >= 0)
      v.shown.latency_ms.push_back(latency);
    res.set_content("ok", "text/plain");
  });

  v.port = options.port == 0 ? v.server.bind_to_any_port(options.host)
                             : (v.server.bind_to_port(options.host, options.port) ? options.port : -1);
  if (v.port <= 0)
    ThrowInputError("", "--port",
                    "cannot serve the live view on " + options.host + ":" +
                        std::to_string(options.port) +
                        " (in use? give another --port, or --port 0 for any free port)");
  v.thread = std::thread([&v] { v.server.listen_after_bind(); });
}

LiveView::~LiveView() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->frame_cv.notify_all();
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

int LiveView::port() const { return impl_->port; }

std::string LiveView::url() const {
  return "http://" + impl_->options.host + ":" + std::to_string(impl_->port) + "/";
}

bool LiveView::has_three() const {
  return !impl_->options.three_dir.empty() &&
         fs::is_regular_file(fs::path(impl_->options.three_dir) / "three.module.js");
}

void LiveView::PublishMesh(const Eigen::Matrix3Xd& vertices, std::int64_t frame,
                           double arrival_unix_ms, double latency_ms) {
  const Eigen::Matrix3Xf f = vertices.cast<float>();
  std::string bytes(reinterpret_cast<const char*>(f.data()), sizeof(float) * f.size());
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->frame_bytes.swap(bytes);
    impl_->frame = frame;
    impl_->arrival_unix_ms = arrival_unix_ms;
    impl_->latency_ms = latency_ms;
  }
  impl_->frame_cv.notify_all();
}

bool LiveView::WantsCameraImage(int camera) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (camera < 0 || camera >= static_cast<int>(impl_->image_asked.size())) return false;
  return std::chrono::steady_clock::now() - impl_->image_asked[camera] < std::chrono::seconds(1);
}

void LiveView::PublishCameraImage(int camera, std::vector<std::uint8_t> jpeg) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (camera < 0 || camera >= static_cast<int>(impl_->images.size())) return;
  impl_->images[camera].assign(jpeg.begin(), jpeg.end());
}

void LiveView::PublishStats(const std::string& json) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->stats_json = json;
}

DisplayStats LiveView::display_stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->shown;
}

}  // namespace meshsteer
