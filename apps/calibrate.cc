// meshsteer calibrate: board videos (or image folders) of every camera -> rig file, report,
// aniposelib TOML.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>

#include "apps/commands.h"
#include "apps/progress_bar.h"
#include "calib/anipose_io.h"
#include "calib/board.h"
#include "calib/calibrate.h"
#include "calib/calibrate_videos.h"
#include "calib/calibration_report.h"
#include "calib/rig_io.h"
#include "core/error.h"
#include <iostream>

namespace meshsteer {
namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

CameraRig ReadAnyRig(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) ThrowInputError(path, "", "no such rig file");
  if (EndsWith(path, ".toml")) return calib::ReadAniposeToml(path);
  return ReadRig(path);
}

// Fractions of the progress bar per stage: detection dominates the run time.
constexpr double kDetectShare = 0.7;

}  // namespace

int RunCalibrate(const CalibrateOptions& options, std::ostream& out) {
  using namespace calib;  // NOLINT: the calibration API
  if (options.board.empty()) {
    ThrowInputError("", "", "calibrate needs --board (a board file or an inline spec such as "
                            "chessboard:cols=9,rows=6,square=0.025)");
  }
  if (options.cameras.empty()) ThrowInputError("", "", "calibrate needs one --camera per camera");
  if (options.output.empty()) ThrowInputError("", "", "calibrate needs -o RIG.yaml");
  const Board board = LoadBoard(options.board);

  std::optional<CameraRig> known;
  if (!options.intrinsics.empty()) known = ReadAnyRig(options.intrinsics);
  else if (options.fix_intrinsics)
    ThrowInputError("", "", "--fix-intrinsics needs --intrinsics RIG (the known intrinsics)");

  ProgressBar bar("calibrate");
  std::mutex mutex;
  std::map<std::string, double> detect_fraction;
  const double num_inputs = static_cast<double>(options.cameras.size());

  DetectInputsOptions detect;
  detect.max_frames = options.max_frames;
  detect.num_threads = options.threads;
  detect.progress = [&](const CalibrationProgress& p) {  // called under DetectBoardInInputs' lock
    if (p.total > 0) detect_fraction[p.item] = std::min(1.0, double(p.done) / p.total);
    double sum = 0;
    for (const auto& [name, f] : detect_fraction) sum += f;
    bar.Update(kDetectShare * sum / num_inputs, "detecting " + p.item);
  };
  std::vector<CameraDetections> cams =
      DetectBoardInInputs(detect, board, options.cameras, options.names);

  if (known) {
    for (CameraDetections& c : cams) {
      const auto id = known->FindCamera(c.name);
      if (!id) {
        std::string list;
        for (const RigCamera& rc : known->cameras) list += (list.empty() ? "" : ", ") + rc.name;
        ThrowInputError(options.intrinsics, "",
                        "holds no camera named '" + c.name + "' (it has " + list +
                            "); name the inputs with --names");
      }
      const Camera& k = known->camera(*id).camera;
      if (k.width_px() != c.image_width_px || k.height_px() != c.image_height_px) {
        ThrowInputError(options.intrinsics, "camera '" + c.name + "'",
                        "image size " + std::to_string(k.width_px()) + " x " +
                            std::to_string(k.height_px()) + " differs from the video's " +
                            std::to_string(c.image_width_px) + " x " +
                            std::to_string(c.image_height_px));
      }
      c.known_intrinsics = k;
      c.fix_intrinsics = options.fix_intrinsics;
    }
  }

  RigOptions rig_options;
  rig_options.share_intrinsics = options.share_intrinsics;
  rig_options.world_frame = options.board_on_floor ? WorldFrame::kBoardOnFloor : WorldFrame::kCamera0;
  rig_options.num_threads = options.threads;
  rig_options.intrinsics.num_threads = options.threads;
  rig_options.progress = [&](const CalibrationProgress& p) {
    double f = kDetectShare;
    if (p.stage == "intrinsics") {
      f += 0.15 * (p.total > 0 ? double(p.done) / p.total : 0);
    } else if (p.stage == "extrinsics") {
      f += 0.15;
    } else if (p.stage == "bundle") {
      f += 0.17 + 0.13 * (p.total > 0 ? double(p.done) / p.total : 0);
    }
    bar.Update(f, p.stage + (p.item.empty() ? "" : " " + p.item));
  };
  const RigSummary summary = CalibrateRig(rig_options, board, cams);
  bar.Update(1.0, summary.success ? "done" : "failed");

  if (!options.report_dir.empty()) WriteReport(options.report_dir, summary, board);
  if (!summary.success) {
    std::cerr << "meshsteer calibrate: calibration failed: " << summary.message << "\n";
    return 2;
  }
  WriteRig(options.output, summary.rig);
  if (!options.anipose.empty()) WriteAniposeToml(options.anipose, summary.rig, 1.0, summary.rms_px);

  out << std::fixed;
  for (const CameraReport& c : summary.cameras) {
    out << "  " << std::left << std::setw(12) << c.name << std::right << " RMS " << std::setprecision(3)
        << c.rms_px << " px, board in " << c.num_views << " of " << c.num_frames_searched
        << " frames, coverage " << std::setprecision(0) << 100 * c.coverage << " %\n";
  }
  out << std::setprecision(3) << "rig RMS " << summary.rms_px << " px";
  if (summary.rigidity_rms_mm >= 0)
    out << std::setprecision(2) << ", board rigidity error " << summary.rigidity_rms_mm << " mm RMS";
  out << "\n";
  for (const std::string& w : summary.warnings) out << "warning: " << w << "\n";
  out << "wrote " << options.output;
  if (!options.anipose.empty()) out << ", " << options.anipose;
  if (!options.report_dir.empty()) out << ", " << options.report_dir << "/report.md";
  out << "\n";
  return 0;
}

}  // namespace meshsteer
