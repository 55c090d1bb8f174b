// meshsteer synth: synthetic scenes (creatures, cameras, marker videos, calibration boards)
// with exact ground truth, from a preset or a scene file.
#include <iomanip>

#include "apps/commands.h"
#include "apps/progress_bar.h"
#include "core/error.h"
#include "samples/scene/scene_options.h"
#include "samples/scene/scene_writer.h"

namespace meshsteer {

int RunSynth(const SynthOptions& options, std::ostream& out) {
  using namespace scene;  // NOLINT: the synthetic-world API
  if (options.list) {
    for (const std::string& name : ListPresets()) {
      out << "  " << std::left << std::setw(26) << name << PresetDescription(name) << "\n";
    }
    return 0;
  }
  if (options.preset.empty() == options.scene_file.empty()) {
    ThrowInputError("", "", "synth needs exactly one of --preset NAME (see --list) or --scene FILE");
  }
  if (options.output_dir.empty()) ThrowInputError("", "", "synth needs -o DIR");
  SceneOptions scene =
      options.preset.empty() ? ReadSceneFile(options.scene_file) : PresetOptions(options.preset);
  if (options.seed) scene.seed = *options.seed;
  if (options.frames > 0) scene.frames = options.frames;
  scene.output.overwrite = options.force;
  ProgressBar bar("synth " + scene.name);
  const SynthSummary s = WriteScene(scene, options.output_dir,
                                    [&bar](double f, const std::string& stage) { bar.Update(f, stage); });
  out << s.message << "\n";
  for (const SynthCameraSummary& c : s.cameras) {
    out << "  " << c.name << ": " << c.frames_written << " frames written, " << c.frames_dropped
        << " dropped, " << std::fixed << std::setprecision(1) << c.mean_visible_points
        << " visible points per frame\n";
  }
  out << "  wrote " << s.out_dir << "/ (see its README.md)\n";
  return 0;
}

}  // namespace meshsteer
