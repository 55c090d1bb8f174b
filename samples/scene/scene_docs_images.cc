// Pictures for docs/synthetic-world.md: for each preset, one frame per camera and the mesh,
// downscaled to 640 x 360 PNG.
//
//   scene_docs_images OUT_DIR [PRESET ...]     (default: every preset)
//
// Files: OUT_DIR/<preset>_cam0.png, ..., OUT_DIR/<preset>_mesh.png.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "samples/scene/scene_writer.h"

namespace {

void Save(const meshsteer::render::Image8& image, const std::filesystem::path& path) {
  cv::Mat bgr(image.height, image.width, CV_8UC3,
              const_cast<std::uint8_t*>(image.data.data()));
  // 640 x 360; noisy images (which PNG compresses badly) at 480 x 270 to stay under 300 KB.
  for (const cv::Size size : {cv::Size(640, 360), cv::Size(480, 270)}) {
    cv::Mat small;
    cv::resize(bgr, small, size, 0, 0, cv::INTER_AREA);
    if (!cv::imwrite(path.string(), small, {cv::IMWRITE_PNG_COMPRESSION, 9})) {
      throw std::runtime_error("cannot write " + path.string());
    }
    if (std::filesystem::file_size(path) < 300 * 1024) break;
  }
  std::printf("  %s (%ju bytes)\n", path.string().c_str(),
              static_cast<std::uintmax_t>(std::filesystem::file_size(path)));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace meshsteer::scene;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR [PRESET ...]\n", argv[0]);
    return 2;
  }
  try {
    const std::filesystem::path out = argv[1];
    std::filesystem::create_directories(out);
    std::vector<std::string> presets(argv + 2, argv + argc);
    if (presets.empty()) presets = ListPresets();
    std::vector<std::vector<std::uint8_t>> meshes_written;  // skip repeats of the same mesh view
    for (const std::string& name : presets) {
      const auto t0 = std::chrono::steady_clock::now();
      const SceneOptions options = PresetOptions(name);
      // A frame a third of the way through (the gait is well under way).
      const ScenePreview preview = RenderScenePreview(options, options.frames / 3);
      std::printf("%s (frame %d):\n", name.c_str(), options.frames / 3);
      for (std::size_t c = 0; c < preview.camera_images.size(); ++c) {
        Save(preview.camera_images[c], out / (name + "_cam" + std::to_string(c) + ".png"));
      }
      if (!preview.mesh_image.empty()) {
        bool repeat = false;
        for (const auto& m : meshes_written) repeat = repeat || m == preview.mesh_image.data;
        if (repeat) {
          std::printf("  (mesh view as an earlier preset's: not written)\n");
        } else {
          Save(preview.mesh_image, out / (name + "_mesh.png"));
          meshes_written.push_back(preview.mesh_image.data);
        }
      }
      std::printf("  %.1f s\n",
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
