#include "apps/command_util.h"

#include <filesystem>
#include <optional>

#include "core/error.h"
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

}  // namespace meshsteer
