// Developer tool (the user-facing command is `meshsteer synth`): writes one scene folder and
// prints the summary, for timing presets.
//
//   scene_write_tool PRESET|SCENE_FILE OUT_DIR [--overwrite]
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "samples/scene/scene_writer.h"

int main(int argc, char** argv) {
  using namespace meshsteer::scene;
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s PRESET|SCENE_FILE OUT_DIR [--overwrite]\n", argv[0]);
    return 2;
  }
  try {
    const std::string what = argv[1];
    const bool file = what.find('.') != std::string::npos;
    SceneOptions options = file ? ReadSceneFile(what) : PresetOptions(what);
    if (argc > 3 && std::strcmp(argv[3], "--overwrite") == 0) options.output.overwrite = true;
    int last = -1;
    const SynthSummary s = WriteScene(options, argv[2], [&](double f, const std::string& stage) {
      const int percent = static_cast<int>(100 * f);
      if (percent != last) {
        std::fprintf(stderr, "\r%3d%% %-40s", percent, stage.c_str());
        last = percent;
      }
    });
    std::fprintf(stderr, "\n");
    std::printf("%s\n", s.message.c_str());
    std::printf("total %.1f s wall, %.1f s CPU (build %.1f s, render %.1f s, other %.1f s)\n",
                s.total_time_s, s.cpu_time_s, s.build_time_s, s.render_time_s, s.write_time_s);
    for (const SynthCameraSummary& c : s.cameras) {
      std::printf("  %s: %d frames written, %d dropped, %.1f visible points per frame\n",
                  c.name.c_str(), c.frames_written, c.frames_dropped, c.mean_visible_points);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
