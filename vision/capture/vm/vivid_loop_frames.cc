// meshsteer_vivid_loop_frames: the host side of the kernel tier's marker loop (docs/capture.md,
// "Kernel tier"). Renders a frame of AprilTags with the synthetic world's renderer (fixed seed, so
// the same frame and ground truth every time) and, after the frame has crossed vivid's output ->
// capture loop inside the VM, detects the tags in what came back.
//
//   meshsteer_vivid_loop_frames render OUT.yuyv            the frame as YUYV (luma; chroma 128)
//   meshsteer_vivid_loop_frames check LOOPED.y             detect in the looped Y plane
//
// `check` prints key=value lines and exits 0 when the looped frame gives exactly the detections
// of the frame that was sent (same ids, same corners: the loop copies pixels), and those find at
// least 4 of the tags visible in the render, each with corners within 0.5 px of the renderer's
// ground truth. Tags the detector misses in the sent frame too are listed, not failed.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "samples/render/renderer.h"
#include "samples/render/test_scenes.h"
#include "vision/detect/apriltag_detector.h"

namespace meshsteer {
namespace {

constexpr int kWidth = 640, kHeight = 480;

struct Rendered {
  std::vector<std::uint8_t> luma;  // kWidth x kHeight
  std::vector<render::PointTruth> truth;
};

Rendered RenderFrame() {
  CameraRig rig;
  rig.cameras = {render::testing::MakeRigCamera(
      "vivid", render::testing::MakeCamera(kWidth, kHeight, 520), Eigen::Vector3d(0.0, 1.2, 1.5),
      Eigen::Vector3d(0.0, 1.1, 0.0))};
  render::RenderOptions options;
  options.tag_size_m = 0.05;
  options.tag_border_m = 0.008;
  auto renderer = render::Renderer::Create(options, rig);
  std::mt19937 rng(3);  // six tags, all found by the default detector in the rendered frame
  const render::Scene scene =
      render::testing::RandomTagScene(rig.cameras[0], &rng, 3, 2, 0.45, 0.7, 30.0 * M_PI / 180);
  const render::RenderedFrame frame = renderer->Render(0, scene, 0);
  Rendered out;
  out.truth = frame.truth;
  out.luma.resize(std::size_t{kWidth} * kHeight);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const double v = 0.114 * frame.image.at(x, y, 0) + 0.587 * frame.image.at(x, y, 1) +
                       0.299 * frame.image.at(x, y, 2);
      out.luma[static_cast<std::size_t>(y * kWidth + x)] =
          static_cast<std::uint8_t>(std::lround(std::min(255.0, v)));
    }
  }
  return out;
}

detect::TagDetectionResult Detect(const std::vector<std::uint8_t>& luma) {
  auto detector = detect::AprilTagDetector::Create(detect::AprilTagDetectorOptions());
  return detector->Detect(
      ImageView{kWidth, kHeight, 1, static_cast<std::size_t>(kWidth), luma.data()});
}

int Check(const std::string& looped_path) {
  std::ifstream in(looped_path, std::ios::binary);
  const std::vector<std::uint8_t> looped((std::istreambuf_iterator<char>(in)),
                                         std::istreambuf_iterator<char>());
  if (looped.size() != std::size_t{kWidth} * kHeight)
    throw std::runtime_error(looped_path + ": " + std::to_string(looped.size()) + " bytes, not a " +
                             std::to_string(kWidth) + "x" + std::to_string(kHeight) + " Y plane");
  const Rendered sent = RenderFrame();
  std::map<int, std::array<Eigen::Vector2d, 4>> truth;
  std::map<int, bool> visible;
  for (const auto& p : sent.truth) {
    if (p.target.rfind("tag", 0) != 0) continue;
    const int id = std::stoi(p.target.substr(3));
    visible[id] = p.visible;
    if (p.point_index >= 1 && p.point_index <= 4)
      truth[id][static_cast<std::size_t>(p.point_index - 1)] = p.pixel;
  }
  std::map<int, detect::TagDetection> reference, through;
  for (const auto& d : Detect(sent.luma).tags) reference[d.id] = d;
  for (const auto& d : Detect(looped).tags) through[d.id] = d;
  long differing = 0;
  for (std::size_t i = 0; i < looped.size(); ++i) differing += looped[i] != sent.luma[i];
  int n_visible = 0, found = 0, wrong = 0, missed_in_sent = 0, lost_in_loop = 0;
  double max_err = 0, max_vs_sent = 0;
  for (const auto& [id, is_visible] : visible) {
    if (!is_visible) continue;
    ++n_visible;
    const auto ref = reference.find(id);
    const auto it = through.find(id);
    const bool in_sent = ref != reference.end() && ref->second.hamming == 0;
    const bool in_loop = it != through.end() && it->second.hamming == 0;
    if (!in_sent) ++missed_in_sent;
    if (in_sent && !in_loop) ++lost_in_loop;
    if (!in_loop) {
      std::printf("tag.%d=missed (%s)\n", id,
                  in_sent ? "found in the frame sent: lost in the loop"
                          : "the detector misses it in the frame sent too");
      continue;
    }
    ++found;
    double err = 0, vs_sent = in_sent ? 0 : 1e9;
    for (std::size_t c = 0; c < 4; ++c) {
      err = std::max(err, (it->second.corners_px[c] - truth[id][c]).norm());
      if (in_sent)
        vs_sent = std::max(vs_sent, (it->second.corners_px[c] - ref->second.corners_px[c]).norm());
    }
    max_err = std::max(max_err, err);
    max_vs_sent = std::max(max_vs_sent, vs_sent);
    std::printf(
        "tag.%d=corners (%.2f, %.2f) (%.2f, %.2f) (%.2f, %.2f) (%.2f, %.2f); error %.3f px\n", id,
        it->second.corners_px[0].x(), it->second.corners_px[0].y(), it->second.corners_px[1].x(),
        it->second.corners_px[1].y(), it->second.corners_px[2].x(), it->second.corners_px[2].y(),
        it->second.corners_px[3].x(), it->second.corners_px[3].y(), err);
  }
  for (const auto& [id, d] : through)
    if (!visible.count(id) || !visible[id]) ++wrong;
  std::printf("marker_pixels_differing=%ld\nmarker_tags_visible=%d\nmarker_tags_found=%d\n",
              differing, n_visible, found);
  std::printf(
      "marker_tags_missed_in_sent_frame=%d\nmarker_tags_lost_in_loop=%d\nmarker_tags_unexpected=%"
      "d\n",
      missed_in_sent, lost_in_loop, wrong);
  std::printf("marker_detections_sent=%zu\nmarker_detections_looped=%zu\n", reference.size(),
              through.size());
  std::printf("marker_corner_error_max_px=%.4f\nmarker_corner_vs_sent_max_px=%.6f\n", max_err,
              max_vs_sent);
  const bool ok = found >= 4 && lost_in_loop == 0 && wrong == 0 &&
                  reference.size() == through.size() && max_err < 0.5 && max_vs_sent < 1e-6;
  std::printf("marker_result=%s\n", ok ? "ok" : "failed");
  return ok ? 0 : 1;
}

int Run(int argc, char** argv) {
  const std::string mode = argc == 3 ? argv[1] : "";
  if (mode == "render") {
    const Rendered r = RenderFrame();
    std::vector<std::uint8_t> yuyv(r.luma.size() * 2, 128);
    for (std::size_t i = 0; i < r.luma.size(); ++i) yuyv[2 * i] = r.luma[i];
    std::ofstream out(argv[2], std::ios::binary);
    out.write(reinterpret_cast<const char*>(yuyv.data()),
              static_cast<std::streamsize>(yuyv.size()));
    if (!out) throw std::runtime_error(std::string("cannot write ") + argv[2]);
    return 0;
  }
  if (mode == "check") return Check(argv[2]);
  std::fprintf(stderr, "usage: meshsteer_vivid_loop_frames render OUT.yuyv | check LOOPED.y\n");
  return 2;
}

}  // namespace
}  // namespace meshsteer

int main(int argc, char** argv) {
  try {
    return meshsteer::Run(argc, argv);
  } catch (const std::exception& e) {
    std::printf("marker_error=%s\nmarker_result=error\n", e.what());
    return 1;
  }
}
