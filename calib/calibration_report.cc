#include "calib/calibration_report.h"

#include <cctype>
#include <filesystem>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace meshsteer::calib {

std::string FormatReport(const RigSummary& s, const Board& board) {
  std::ostringstream o;
  o << std::fixed;
  o << "meshsteer calibration report\n";
  o << "board: " << board.ToSpec() << "\n";
  o << "result: " << (s.success ? "success" : "FAILED") << " - " << s.message << "\n\n";
  o << "cameras (RMS = sqrt(mean squared reprojection error) over inlier corners, pixels)\n";
  for (std::size_t c = 0; c < s.cameras.size(); ++c) {
    const CameraReport& cr = s.cameras[c];
    o << "  " << cr.name << ":\n";
    o << std::setprecision(3) << "    RMS " << cr.rms_px << " px (intrinsics stage "
      << cr.intrinsics.rms_px << " px, OpenCV initialiser " << cr.intrinsics.opencv_rms_px << " px)\n";
    o << "    views: board found in " << cr.num_views << " of " << cr.num_frames_searched
      << " frames searched; " << cr.intrinsics.num_views_used << " used for intrinsics, "
      << cr.num_views_in_bundle << " in the joint adjustment (" << cr.num_points_in_bundle
      << " corners, " << cr.num_outliers << " rejected)\n";
    o << std::setprecision(0) << "    coverage: " << 100 * cr.coverage << " % of the image (8 x 6 cells)\n";
    if (c < s.rig.cameras.size()) {
      const Camera& cam = s.rig.cameras[c].camera;
      o << std::setprecision(2) << "    focal " << cam.fx() << " +- " << cr.stddev[0] << ", "
        << cam.fy() << " +- " << cr.stddev[1] << " px; principal point " << cam.cx() << " +- "
        << cr.stddev[2] << ", " << cam.cy() << " +- " << cr.stddev[3] << " px\n";
      o << std::setprecision(5) << "    distortion k1 " << cam.params()[4] << " k2 " << cam.params()[5]
        << " p1 " << cam.params()[6] << " p2 " << cam.params()[7] << " k3 " << cam.params()[8] << "\n";
      const Eigen::Vector3d centre = s.rig.cameras[c].cam_from_world.Inverse().translation;
      o << std::setprecision(4) << "    position " << centre.x() << " " << centre.y() << " "
        << centre.z() << " m (1-sigma " << std::setprecision(2) << 1000 * cr.position_stddev_m.x()
        << " " << 1000 * cr.position_stddev_m.y() << " " << 1000 * cr.position_stddev_m.z() << " mm)\n";
    }
    o << std::setprecision(2) << "    board depth " << cr.min_depth_m << " - " << cr.max_depth_m
      << " m; largest tilt " << std::setprecision(1) << cr.intrinsics.max_tilt_deg << " deg; intrinsics "
      << (cr.intrinsics_refined_in_bundle ? "refined in the joint adjustment" : "from the per-camera stage") << "\n";
  }
  if (!s.pairs.empty()) {
    o << "\npairs\n";
    for (const PairReport& p : s.pairs) {
      o << "  " << s.cameras[p.camera_a].name << " - " << s.cameras[p.camera_b].name << ": "
        << p.shared_views << " shared views (" << p.inlier_views << " consistent)"
        << (p.in_spanning_tree ? ", in the spanning tree" : "") << std::setprecision(1)
        << "; per-view spread " << std::setprecision(3) << p.spread_rotation_deg << " deg, "
        << std::setprecision(1) << p.spread_translation_mm << " mm; baseline "
        << std::setprecision(1) << 1000 * p.baseline_m << " mm";
      if (p.rigidity_rms_mm >= 0) o << std::setprecision(2) << "; rigidity " << p.rigidity_rms_mm << " mm RMS";
      o << "\n";
    }
  }
  o << "\nrig\n" << std::setprecision(3) << "  RMS " << s.rms_px << " px over " << s.num_points_in_bundle
    << " corners in " << s.num_frames_in_bundle << " frames (" << s.num_outliers
    << " rejected; before the joint adjustment " << s.initial_rms_px << " px)\n";
  if (s.rigidity_rms_mm >= 0) {
    o << std::setprecision(2) << "  board rigidity: " << s.rigidity_rms_mm << " mm RMS, " << s.rigidity_max_mm
      << " mm max, over " << s.rigidity_frames
      << " frames (corners triangulated from the rig vs the board's true shape)\n";
  } else {
    o << "  board rigidity: not measured (no frame seen by two cameras)\n";
  }
  o << std::setprecision(1) << "  time " << s.time_s << " s\n";
  o << "\nwarnings\n";
  if (s.warnings.empty()) o << "  none\n";
  for (const std::string& w : s.warnings) o << "  - " << w << "\n";
  return o.str();
}

namespace {

std::string SafeName(std::string name) {
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_') ch = '_';
  return name;
}

}  // namespace

std::string FormatReportMarkdown(const RigSummary& s, const Board& board) {
  std::ostringstream o;
  o << std::fixed;
  o << "# meshsteer calibration report\n\n";
  o << "Board `" << board.ToSpec() << "`. Result: **" << (s.success ? "success" : "FAILED") << "** - "
    << s.message << ".\n\n";
  o << "## Rig\n\n";
  if (s.rigidity_rms_mm >= 0) {
    o << std::setprecision(2) << "- **Board rigidity error: " << s.rigidity_rms_mm << " mm RMS** ("
      << s.rigidity_max_mm << " mm max, " << s.rigidity_frames
      << " frames): board corners triangulated from the calibrated rig against the board's "
         "true shape.\n";
  } else {
    o << "- Board rigidity error: not measured (no frame was seen by two cameras).\n";
  }
  o << std::setprecision(3) << "- Reprojection RMS " << s.rms_px << " px over " << s.num_points_in_bundle
    << " corners in " << s.num_frames_in_bundle << " frames (" << s.num_outliers
    << " rejected as outliers; " << s.initial_rms_px << " px before the joint adjustment).\n\n";
  o << "## Warnings\n\n";
  if (s.warnings.empty()) o << "None.\n";
  for (const std::string& w : s.warnings) o << "- " << w << "\n";
  o << "\n## Cameras\n\n";
  o << "| camera | RMS px | views (found / searched) | in adjustment | corners | rejected | coverage "
       "| fx px | fy px | cx px | cy px | depth m | max tilt deg | intrinsics |\n";
  o << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t c = 0; c < s.cameras.size(); ++c) {
    const CameraReport& cr = s.cameras[c];
    o << "| " << cr.name << " | " << std::setprecision(3) << cr.rms_px << " | " << cr.num_views << " / "
      << cr.num_frames_searched << " | " << cr.num_views_in_bundle << " | " << cr.num_points_in_bundle
      << " | " << cr.num_outliers << " | " << std::setprecision(0) << 100 * cr.coverage << " % | ";
    if (c < s.rig.cameras.size()) {
      const Camera& cam = s.rig.cameras[c].camera;
      o << std::setprecision(2) << cam.fx() << " +- " << cr.stddev[0] << " | " << cam.fy() << " +- "
        << cr.stddev[1] << " | " << cam.cx() << " +- " << cr.stddev[2] << " | " << cam.cy() << " +- "
        << cr.stddev[3] << " | ";
    } else {
      o << "- | - | - | - | ";
    }
    o << std::setprecision(2) << cr.min_depth_m << " - " << cr.max_depth_m << " | " << std::setprecision(1)
      << cr.intrinsics.max_tilt_deg << " | "
      << (cr.intrinsics_refined_in_bundle ? "refined jointly" : "per-camera stage") << " |\n";
  }
  if (!s.pairs.empty()) {
    o << "\n## Camera pairs\n\n| pair | shared views | consistent | spanning tree | spread deg | "
         "spread mm | baseline mm | rigidity mm |\n|---|---|---|---|---|---|---|---|\n";
    for (const PairReport& p : s.pairs) {
      o << "| " << s.cameras[p.camera_a].name << " - " << s.cameras[p.camera_b].name << " | "
        << p.shared_views << " | " << p.inlier_views << " | " << (p.in_spanning_tree ? "yes" : "no")
        << " | " << std::setprecision(3) << p.spread_rotation_deg << " | " << std::setprecision(1)
        << p.spread_translation_mm << " | " << 1000 * p.baseline_m << " | ";
      if (p.rigidity_rms_mm >= 0) o << std::setprecision(2) << p.rigidity_rms_mm;
      else o << "-";
      o << " |\n";
    }
  }
  o << "\n## Coverage\n\nWhere in each image the board's corners were detected (8 x 6 cells).\n\n";
  for (const CameraReport& cr : s.cameras)
    o << "![" << cr.name << "](coverage_" << SafeName(cr.name) << ".png)\n";
  o << "\n## Full text report\n\n```\n" << FormatReport(s, board) << "```\n";
  return o.str();
}

void WriteReport(const std::string& dir, const RigSummary& s, const Board& board) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (!std::filesystem::is_directory(dir, ec)) ThrowInputError(dir, "", "cannot create the report folder");
  {
    AtomicOutputFile out((std::filesystem::path(dir) / "report.txt").string());
    out.stream() << FormatReport(s, board);
    out.Commit();
  }
  {
    AtomicOutputFile out((std::filesystem::path(dir) / "report.md").string());
    out.stream() << FormatReportMarkdown(s, board);
    out.Commit();
  }
  for (std::size_t c = 0; c < s.cameras.size() && c < s.rig.cameras.size(); ++c) {
    const CameraReport& cr = s.cameras[c];
    const int w = s.rig.cameras[c].camera.width_px(), h = s.rig.cameras[c].camera.height_px();
    const double scale = std::min(1.0, 800.0 / std::max(w, h));
    const int W = std::max(1, static_cast<int>(w * scale)), H = std::max(1, static_cast<int>(h * scale));
    cv::Mat img(H, W, CV_8UC3, cv::Scalar(40, 40, 40));
    for (int i = 1; i < 8; ++i) cv::line(img, {i * W / 8, 0}, {i * W / 8, H}, cv::Scalar(90, 90, 90));
    for (int i = 1; i < 6; ++i) cv::line(img, {0, i * H / 6}, {W, i * H / 6}, cv::Scalar(90, 90, 90));
    for (int k = 0; k < cr.points_px.cols(); ++k) {
      const cv::Point p(static_cast<int>(cr.points_px(0, k) * scale), static_cast<int>(cr.points_px(1, k) * scale));
      cv::circle(img, p, 1, cv::Scalar(80, 220, 80), cv::FILLED);
    }
    std::ostringstream label;
    label << cr.name << ": " << cr.points_px.cols() << " corners, coverage " << static_cast<int>(100 * cr.coverage) << " %";
    cv::putText(img, label.str(), {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1);
    const std::string path =
        (std::filesystem::path(dir) / ("coverage_" + SafeName(cr.name) + ".png")).string();
    bool ok = false;
    try {
      ok = cv::imwrite(path, img);
    } catch (const cv::Exception&) {
    }
    if (!ok) ThrowInputError(path, "", "cannot write the coverage picture");
  }
}

}  // namespace meshsteer::calib
