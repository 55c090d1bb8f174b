// meshsteer info FILE...: what a marker, mesh or calibration file holds.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "apps/commands.h"
#include "calib/rig_io.h"
#include "core/error.h"
#include "transfer/mesh_io.h"

namespace meshsteer {
namespace {

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

void PrintMarkers(const std::string& path, const MarkerTrajectories& t, std::ostream& out) {
  const int f = t.num_frames(), m = t.num_markers();
  out << path << ": marker trajectories\n";
  if (!t.description.empty()) out << "  source:    " << t.description << "\n";
  out << "  frames:    " << f << "\n  markers:   " << m << "\n";
  if (f > 0) {
    const double duration = t.timestamp_s(f - 1) - t.timestamp_s(0);
    if (t.rate_hz() > 0) {
      out << "  rate:      " << Fixed(t.rate_hz(), 3) << " Hz\n";
    } else {
      out << "  rate:      per-frame timestamps (not uniform)\n";
    }
    out << "  time:      " << Fixed(t.timestamp_s(0), 4) << " .. " << Fixed(t.timestamp_s(f - 1), 4)
        << " s (" << Fixed(duration, 3) << " s)\n";
  }
  const long total = static_cast<long>(f) * m;
  const int valid = t.CountValid();
  out << "  missing:   " << (total - valid) << " of " << total << " values";
  if (total > 0) out << " (" << Fixed(100.0 * (total - valid) / total, 2) << " %)";
  out << "\n";
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (int i = 0; i < f; ++i) {
    for (int j = 0; j < m; ++j) {
      if (!t.valid(i, j)) continue;
      lo = lo.cwiseMin(t.position(i, j));
      hi = hi.cwiseMax(t.position(i, j));
    }
  }
  if (valid > 0) {
    out << "  range (m): x " << Fixed(lo.x(), 4) << " .. " << Fixed(hi.x(), 4) << ", y "
        << Fixed(lo.y(), 4) << " .. " << Fixed(hi.y(), 4) << ", z " << Fixed(lo.z(), 4) << " .. "
        << Fixed(hi.z(), 4) << "\n";
  }
  out << "  labels (valid frames):\n";
  for (int j = 0; j < m; ++j) {
    out << "    " << std::left << std::setw(24) << t.name(j) << std::right << " "
        << t.CountValid(j) << "/" << f << "\n";
  }
}

void PrintMesh(const std::string& path, const MeshSequence& seq, std::ostream& out) {
  out << path << ": mesh sequence\n";
  if (!seq.description.empty()) out << "  source:    " << seq.description << "\n";
  out << "  frames:    " << seq.num_frames() << "\n  vertices:  " << seq.num_vertices() << "\n";
  out << "  faces:     " << seq.topology.num_faces() << " (" << seq.topology.NumTriangles()
      << " triangles after fan triangulation)\n";
  if (seq.rate_hz > 0) out << "  rate:      " << Fixed(seq.rate_hz, 3) << " Hz\n";
  if (seq.num_frames() > 0 && seq.num_vertices() > 0) {
    const Eigen::Matrix3Xd& x = seq.frames.front();
    const Eigen::Vector3d lo = x.rowwise().minCoeff(), hi = x.rowwise().maxCoeff();
    out << "  frame 1 bounding box: x " << Fixed(lo.x(), 4) << " .. " << Fixed(hi.x(), 4) << ", y "
        << Fixed(lo.y(), 4) << " .. " << Fixed(hi.y(), 4) << ", z " << Fixed(lo.z(), 4) << " .. "
        << Fixed(hi.z(), 4) << " (diagonal " << Fixed((hi - lo).norm(), 4) << ")\n";
    double max_move = 0;
    for (const Eigen::Matrix3Xd& frame : seq.frames) {
      max_move = std::max(max_move, (frame - x).colwise().norm().maxCoeff());
    }
    out << "  largest vertex displacement from frame 1: " << Fixed(max_move, 4) << "\n";
  }
}

void PrintRig(const std::string& path, const CameraRig& rig, std::ostream& out) {
  out << path << ": camera rig, " << rig.num_cameras() << " camera(s)\n";
  std::vector<Eigen::Vector3d> centres;
  for (const RigCamera& c : rig.cameras) {
    const Eigen::Vector3d centre = c.cam_from_world.Inverse().translation;
    centres.push_back(centre);
    const Camera& k = c.camera;
    out << "  " << c.name << ": " << k.width_px() << " x " << k.height_px() << " px, f "
        << Fixed(k.fx(), 1) << " / " << Fixed(k.fy(), 1) << " px, c (" << Fixed(k.cx(), 1) << ", "
        << Fixed(k.cy(), 1) << "), dist [";
    for (int i = 0; i < 5; ++i) out << (i ? " " : "") << Fixed(k.Distortion()[i], 4);
    const double hfov = 2 * std::atan(0.5 * k.width_px() / k.fx()) * 180 / M_PI;
    out << "], hfov " << Fixed(hfov, 1) << " deg, centre (" << Fixed(centre.x(), 3) << ", "
        << Fixed(centre.y(), 3) << ", " << Fixed(centre.z(), 3) << ") m\n";
  }
  for (std::size_t a = 0; a < centres.size(); ++a) {
    for (std::size_t b = a + 1; b < centres.size(); ++b) {
      out << "  baseline " << rig.cameras[a].name << " - " << rig.cameras[b].name << ": "
          << Fixed((centres[a] - centres[b]).norm(), 4) << " m\n";
    }
  }
}

}  // namespace

int RunInfo(const InfoOptions& options, std::ostream& out) {
  for (std::size_t i = 0; i < options.files.size(); ++i) {
    const std::string& path = options.files[i];
    if (i > 0) out << "\n";
    switch (ClassifyPath(path)) {
      case FileKind::kMarkers:
        PrintMarkers(path, ReadMarkers(path, options.markers), out);
        break;
      case FileKind::kMesh: {
        MeshReadOptions mesh_options;
        mesh_options.base_mesh = options.base_mesh;
        PrintMesh(path, ReadMeshSequence(path, mesh_options), out);
        break;
      }
      case FileKind::kRig:
        PrintRig(path, ReadRig(path), out);
        break;
      case FileKind::kUnknown:
        ThrowInputError(path, "",
                        "unknown file type (expected markers .c3d .trc .csv .txt .bvh, meshes "
                        ".obj .ply .off .glb .gltf .pc2 or a folder of frames, or a rig .yaml)");
    }
  }
  return 0;
}

}  // namespace meshsteer
