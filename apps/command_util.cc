#include "apps/command_util.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <set>

#include "core/camera_rig.h"
#include "core/error.h"
#include "vision/capture/frame_source.h"
#include "vision/capture/v4l2_frame_source.h"
#include "transfer/mesh_io.h"

namespace meshsteer {

void RefuseToOverwrite(const std::string& path, bool force) {
  std::error_code ec;
  if (!force && std::filesystem::exists(path, ec)) {
    ThrowInputError(path, "", "output exists (use --force to replace it)");
  }
}

std::string WriteMeshOutput(const std::string& path, const MeshSequence& sequence,
                            const std::string& format_name, bool force) {
  std::optional<MeshFormat> format =
      format_name.empty() ? MeshFormatFromPath(path) : MeshFormatFromName(format_name);
  if (!format_name.empty() && !format) {
    ThrowInputError("", "", "unknown mesh format '" + format_name + "' (obj, ply, off, glb, pc2)");
  }
  // A name without a mesh extension is a folder of OBJ frames.
  if (!format) format = MeshFormat::kObj;
  MeshWriteOptions write_options;
  write_options.overwrite = force;
  const bool single_file_name = format_name.empty() && *format != MeshFormat::kGltf &&
                                *format != MeshFormat::kPc2 && MeshFormatFromPath(path).has_value();
  if (single_file_name) {
    // "x.obj" names one file: only a one-frame sequence fits in it.
    if (sequence.num_frames() != 1) {
      ThrowInputError(path, "",
                      "a sequence of " + std::to_string(sequence.num_frames()) +
                          " frames goes to a folder: give a folder name (and --format obj|ply|off)");
    }
    WriteMesh(path, PolygonMesh{sequence.topology, sequence.frames.front()}, format, write_options);
  } else {
    WriteMeshSequence(path, sequence, *format, write_options);
  }
  return MeshFormatName(*format);
}

Eigen::Vector3d ParseAxis(const std::string& text, const std::string& option) {
  const bool negative = !text.empty() && text[0] == '-';
  const std::string axis = negative ? text.substr(1) : text;
  Eigen::Vector3d v;
  if (axis == "x") v = Eigen::Vector3d::UnitX();
  else if (axis == "y") v = Eigen::Vector3d::UnitY();
  else if (axis == "z") v = Eigen::Vector3d::UnitZ();
  else ThrowInputError("", option, "expected x, y, z, -x, -y or -z, found '" + text + "'");
  return negative ? Eigen::Vector3d(-v) : v;
}

Eigen::Matrix3d ParseMarkerAxes(const std::string& text, const std::string& option) {
  if (text.empty()) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
  std::size_t start = 0;
  for (int row = 0; row < 3; ++row) {
    const std::size_t comma = text.find(',', start);
    if ((row < 2) != (comma != std::string::npos))
      ThrowInputError("", option, "expected three axes A,B,C (e.g. y,z,x), found '" + text + "'");
    const std::string axis = text.substr(start, row < 2 ? comma - start : std::string::npos);
    r.row(row) = ParseAxis(axis, option).transpose();  // mesh axis `row` = this marker axis
    start = comma + 1;
  }
  if (!r.isUnitary(1e-9) || r.determinant() < 0)
    ThrowInputError("", option, "'" + text + "' is not a rotation (each axis once, right-handed)");
  return r;
}

void TransformMarkers(const Eigen::Matrix3d& rotation, double scale, MarkerTrajectories* markers) {
  for (int f = 0; f < markers->num_frames(); ++f)
    for (int k = 0; k < markers->num_markers(); ++k)
      if (markers->valid(f, k)) markers->Set(f, k, scale * (rotation * markers->position(f, k)));
}

// The markers' layout for telling same-coloured markers apart: the spec's vertices in a mesh's
// first frame, or in a trained model's rest mesh (by name). Empty without --reference.
Eigen::Matrix3Xd ReferenceLayout(const std::string& path, const reconstruct::TrackingSpec& spec,
                                 const std::string& spec_path) {
  const int m = static_cast<int>(spec.markers.size());
  if (path.empty()) return Eigen::Matrix3Xd();
  Eigen::Matrix3Xd layout(3, m);
  if (std::filesystem::path(path).extension() == ".msm") {
    const Model model = LoadModel(path);
    for (int k = 0; k < m; ++k) {
      const auto it = std::find(model.spec.names.begin(), model.spec.names.end(), spec.markers[k].name);
      if (it == model.spec.names.end())
        ThrowInputError(path, "",
                        "the model has no marker '" + spec.markers[k].name + "' of " + spec_path +
                            ": was it trained with another marker spec?");
      layout.col(k) = model.rest.col(model.spec.vertices[it - model.spec.names.begin()]);
    }
    return layout;
  }
  const MeshSequence mesh = ReadMeshSequence(path);
  for (int k = 0; k < m; ++k) {
    const int v = spec.markers[k].vertex;
    if (v < 0 || v >= mesh.num_vertices())
      ThrowInputError(spec_path, "marker " + spec.markers[k].name,
                      v < 0 ? "--reference needs the marker's `vertex:`"
                            : "vertex " + std::to_string(v) + " is outside the reference mesh " +
                                  path + " (" + std::to_string(mesh.num_vertices()) + " vertices)");
    layout.col(k) = mesh.frames[0].col(v);
  }
  return layout;
}

// The model's markers must all be tracked: a model trained with another spec is refused.
void CheckModelAgainstSpec(const Model& model, const std::string& model_path,
                           const reconstruct::TrackingSpec& spec, const std::string& spec_path) {
  std::set<std::string> tracked;
  for (const reconstruct::TrackedMarker& m : spec.markers) tracked.insert(m.name);
  std::string missing;
  int count = 0;
  for (const std::string& name : model.spec.names)
    if (!tracked.count(name)) {
      if (count < 6) missing += (missing.empty() ? "" : ", ") + name;
      ++count;
    }
  if (count > 0)
    ThrowInputError(model_path, "",
                    "the model was trained with another marker spec: " + std::to_string(count) +
                        " of its " + std::to_string(model.spec.names.size()) + " markers (" +
                        missing + (count > 6 ? ", ..." : "") + ") are not tracked by " + spec_path);
}

std::string RigNames(const CameraRig& rig) {
  std::string s;
  for (const RigCamera& c : rig.cameras) s += (s.empty() ? "" : " ") + c.name;
  return s;
}

void CheckCamerasMatchRig(const CameraRig& rig, const std::string& rig_path,
                          const std::vector<std::string>& cameras) {
  const int n = static_cast<int>(cameras.size());
  if (rig.num_cameras() != n)
    ThrowInputError(rig_path, "",
                    "the rig has " + std::to_string(rig.num_cameras()) + " cameras (" +
                        RigNames(rig) + ") but " + std::to_string(n) +
                        " were given with --camera; give one video or device per rig camera, in "
                        "the rig's order");
  for (int c = 0; c < n; ++c) {
    const std::string stem = std::filesystem::path(cameras[c]).stem().string();
    const std::optional<CameraId> named = rig.FindCamera(stem);
    if (named && named->value != c)
      ThrowInputError(cameras[c], "",
                      "this is --camera number " + std::to_string(c + 1) +
                          ", where the rig has camera '" + rig.cameras[c].name +
                          "', but its name is that of the rig's camera number " +
                          std::to_string(named->value + 1) +
                          "; give the videos in the rig's order (" + RigNames(rig) + ")");
  }
}

void CheckOneTake(const std::vector<std::string>& paths,
                  const std::vector<const capture::FrameSource*>& sources) {
  MESHSTEER_CHECK(paths.size() == sources.size());
  int first = -1;
  for (std::size_t c = 0; c < sources.size(); ++c) {
    if (capture::IsV4l2DevicePath(paths[c])) continue;
    if (first < 0) {
      first = static_cast<int>(c);
      continue;
    }
    const capture::FrameSource &a = *sources[first], &b = *sources[c];
    if (a.rate_hz() > 0 && b.rate_hz() > 0 &&
        std::fabs(b.rate_hz() - a.rate_hz()) > 1e-3 * a.rate_hz())
      ThrowInputError(paths[c], "",
                      "its frame rate is " + std::to_string(b.rate_hz()) + " Hz but " +
                          paths[first] + " runs at " + std::to_string(a.rate_hz()) +
                          " Hz: the videos must be of one take, recorded at one rate");
    if (a.frame_count() > 0 && b.frame_count() > 0 && b.frame_count() != a.frame_count())
      ThrowInputError(paths[c], "",
                      "it has " + std::to_string(b.frame_count()) + " frames but " +
                          paths[first] + " has " + std::to_string(a.frame_count()) +
                          ": the videos must be of one take, covering the same frames (trim "
                          "them to one length)");
  }
}

}  // namespace meshsteer
