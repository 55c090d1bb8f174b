// The live view of `meshsteer live` (issue 7): a web page served on localhost that shows the
// steered mesh (three.js, streamed vertex frames), the camera images with their detections and
// the latency from frame arrival to displayed mesh.
//
//   GET /                 the page
//   GET /three/FILE       three.js (three.module.js, three.core.js) from the three.js build folder
//   GET /mesh             topology: {"vertices": N, "triangles": [i, j, k, ...], ...} (JSON)
//   GET /frame?after=K    the next mesh frame after K (waits up to 1 s; 204 if none): N x 3
//                         little-endian float32 positions; headers X-Frame, X-Arrival-Ms (frame
//                         arrival, ms since the Unix epoch), X-Latency-Ms (arrival -> mesh)
//   GET /camera/C.jpg     camera C's latest image with its detections (JPEG)
//   GET /stats            the pipeline's figures (JSON)
//   POST /shown           the page reports a displayed frame: frame=K&latency_ms=L (arrival ->
//                         on screen, the page's clock = this machine's)
#ifndef MESHSTEER_APPS_LIVE_VIEW_H_
#define MESHSTEER_APPS_LIVE_VIEW_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "transfer/mesh_sequence.h"

namespace meshsteer {

struct LiveViewOptions {
  std::string host = "127.0.0.1";
  int port = 8765;          // 0: any free port
  std::string three_dir;    // folder with three.module.js; empty or missing: the page says so
  std::vector<std::string> camera_names;
  std::string title;        // shown on the page
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  // the mesh's up axis
};

// What the page reported back.
struct DisplayStats {
  std::int64_t frames_shown = 0;
  std::int64_t last_frame_shown = -1;
  std::vector<double> latency_ms;  // arrival -> on screen, per shown frame (the last 100000)
};

class LiveView {
 public:
  // Starts serving on its own threads. InputError when the address cannot be bound.
  LiveView(const LiveViewOptions& options, const MeshTopology& topology, int num_vertices);
  ~LiveView();  // stops the server
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;

  int port() const;
  std::string url() const;
  bool has_three() const;  // three.module.js found

  // A new mesh frame (3 x N, float precision is sent).
  void PublishMesh(const Eigen::Matrix3Xd& vertices, std::int64_t frame, double arrival_unix_ms,
                   double latency_ms);
  // The page asked for camera c's image in the last second.
  bool WantsCameraImage(int camera) const;
  void PublishCameraImage(int camera, std::vector<std::uint8_t> jpeg);
  // The pipeline's figures as a JSON object (served at /stats).
  void PublishStats(const std::string& json);
  DisplayStats display_stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The page (HTML + JavaScript, no external resources but /three/).
const std::string& LiveViewPage();

}  // namespace meshsteer

#endif  // MESHSTEER_APPS_LIVE_VIEW_H_
