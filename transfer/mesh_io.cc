// Format dispatch, frame folders, options and small shared helpers.
#include "transfer/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "transfer/mesh_io_internal.h"

namespace meshsteer {

namespace fs = std::filesystem;

// ------------------------------------------------------------------------------------------
// Internal helpers

namespace internal {

std::string ReadWholeFile(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) ThrowInputError(path, "", "is a folder, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError(path, "", "cannot open for reading");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) ThrowInputError(path, "", "cannot determine the file size");
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (size > 0 && !in.read(bytes.data(), size)) ThrowInputError(path, "", "read failed");
  return bytes;
}

void WriteFileAtomically(const fs::path& path, const std::string& bytes, bool overwrite) {
  std::error_code ec;
  if (!overwrite && fs::exists(path, ec)) {
    ThrowInputError(path.string(), "", "exists (not overwriting)");
  }
  if (fs::is_directory(path, ec)) ThrowInputError(path.string(), "", "is a folder");
  AtomicOutputFile out(path);
  out.stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.Commit();
}

void AppendShortestDouble(std::string* out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

std::string Excerpt(std::string_view text, std::size_t max_chars) {
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < max_chars; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    out += (c >= 32 && c < 127) ? static_cast<char>(c) : '?';
  }
  if (text.size() > max_chars) out += "...";
  return out;
}

std::string LowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace internal

namespace {

using internal::LowerExtension;

const char* Extension(MeshFormat format) {
  switch (format) {
    case MeshFormat::kObj:
      return ".obj";
    case MeshFormat::kPly:
      return ".ply";
    case MeshFormat::kOff:
      return ".off";
    case MeshFormat::kGltf:
      return ".glb";
    case MeshFormat::kPc2:
      return ".pc2";
  }
  return "";
}

bool IsFrameFileFormat(MeshFormat format) {
  return format == MeshFormat::kObj || format == MeshFormat::kPly || format == MeshFormat::kOff;
}

PolygonMesh ParseMeshBytes(const std::string& bytes, const std::string& name, MeshFormat format) {
  const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
  switch (format) {
    case MeshFormat::kObj:
      return ParseObj(data, bytes.size(), name);
    case MeshFormat::kPly:
      return ParsePly(data, bytes.size(), name);
    case MeshFormat::kOff:
      return ParseOff(data, bytes.size(), name);
    default:
      break;
  }
  ThrowInputError(name, "", MeshFormatName(format) + " is not a single-mesh format");
}

std::string FaceText(const MeshTopology& topology, int f) {
  std::string text = "(";
  for (int k = 0; k < topology.FaceSize(f); ++k) {
    if (k > 0) text += ' ';
    text += std::to_string(topology.FaceVertex(f, k));
  }
  return text + ")";
}

// What differs between two topologies ("" if nothing); `reference` names b.
std::string DescribeTopologyDifference(const MeshTopology& a, const MeshTopology& b,
                                       const std::string& reference) {
  if (a.num_faces() != b.num_faces()) {
    return std::to_string(a.num_faces()) + " faces, expected " + std::to_string(b.num_faces()) +
           " as in " + reference;
  }
  for (int f = 0; f < a.num_faces(); ++f) {
    const bool same = a.FaceSize(f) == b.FaceSize(f) &&
                      std::equal(a.FaceBegin(f), a.FaceBegin(f) + a.FaceSize(f), b.FaceBegin(f));
    if (!same) {
      return "face " + std::to_string(f + 1) + " is " + FaceText(a, f) + " (0-based), expected " +
             FaceText(b, f) + " as in " + reference;
    }
  }
  return "";
}

MeshSequence ReadFolder(const fs::path& folder, const MeshReadOptions& options) {
  const std::string folder_name = folder.string();
  std::map<MeshFormat, std::vector<fs::path>> files;
  std::error_code ec;
  fs::directory_iterator it(folder, ec);
  if (ec) ThrowInputError(folder_name, "", "cannot list the folder: " + ec.message());
  for (const fs::directory_entry& entry : it) {
    const std::string file_name = entry.path().filename().string();
    if (file_name.empty() || file_name[0] == '.') continue;
    std::error_code status_ec;
    if (!entry.is_regular_file(status_ec)) continue;
    const std::optional<MeshFormat> format = MeshFormatFromPath(file_name);
    if (format && IsFrameFileFormat(*format)) files[*format].push_back(entry.path());
  }
  MeshFormat format;
  if (options.format) {
    format = *options.format;
    if (!IsFrameFileFormat(format)) {
      ThrowInputError(
          folder_name, "",
          "is a folder; a folder holds OBJ, PLY or OFF frames, not " + MeshFormatName(format));
    }
  } else if (files.size() == 1) {
    format = files.begin()->first;
  } else if (files.empty()) {
    ThrowInputError(folder_name, "", "no .obj, .ply or .off frame files in the folder");
  } else {
    std::string kinds;
    for (const auto& [f, list] : files) {
      kinds += (kinds.empty() ? "" : ", ") + std::to_string(list.size()) + " " + MeshFormatName(f);
    }
    ThrowInputError(
        folder_name, "",
        "holds frame files of several formats (" + kinds + "); choose one with the format option");
  }
  std::vector<fs::path>& paths = files[format];
  if (paths.empty()) {
    ThrowInputError(folder_name, "", "no " + std::string(Extension(format)) + " frame files");
  }
  std::sort(paths.begin(), paths.end(), [](const fs::path& a, const fs::path& b) {
    return NaturalLess(a.filename().string(), b.filename().string());
  });

  MeshSequence sequence;
  sequence.frames.reserve(paths.size());
  sequence.frame_names.reserve(paths.size());
  const std::string first_name = paths.front().filename().string();
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const std::string file = paths[i].string();
    PolygonMesh mesh = ParseMeshBytes(internal::ReadWholeFile(file), file, format);
    if (i == 0) {
      sequence.topology = std::move(mesh.topology);
    } else {
      if (mesh.positions.cols() != sequence.frames.front().cols()) {
        ThrowInputError(file, AtFrame(i + 1),
                        std::to_string(mesh.positions.cols()) + " vertices, expected " +
                            std::to_string(sequence.frames.front().cols()) + " as in " +
                            first_name);
      }
      const std::string difference =
          DescribeTopologyDifference(mesh.topology, sequence.topology, first_name);
      if (!difference.empty()) ThrowInputError(file, AtFrame(i + 1), difference);
    }
    sequence.frames.push_back(std::move(mesh.positions));
    sequence.frame_names.push_back(paths[i].stem().string());
  }
  sequence.description = std::to_string(paths.size()) + " " + MeshFormatName(format) +
                         " frame files in " + folder_name + " (" + first_name + " ... " +
                         paths.back().filename().string() + ")";
  return sequence;
}

// The rest pose (and, for a sequence without faces, the topology) from options.base_mesh.
void ApplyBaseMesh(const PolygonMesh& base, const std::string& base_name,
                   const std::string& sequence_name, MeshSequence* sequence) {
  if (base.positions.cols() != sequence->num_vertices()) {
    ThrowInputError(base_name, "",
                    "base mesh has " + std::to_string(base.positions.cols()) + " vertices, but " +
                        sequence_name + " has " + std::to_string(sequence->num_vertices()));
  }
  if (sequence->topology.empty()) {
    sequence->topology = base.topology;
  } else {
    const std::string difference =
        DescribeTopologyDifference(base.topology, sequence->topology, sequence_name);
    if (!difference.empty()) ThrowInputError(base_name, "base mesh", difference);
  }
  sequence->rest = base.positions;
  sequence->description +=
      (sequence->description.empty() ? "" : "; ") + std::string("rest pose from ") + base_name;
}

// Folder output may replace an existing folder only if it holds nothing but `extension` files.
void CheckReplaceableFolder(const fs::path& path, const std::string& extension, bool overwrite) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  if (!fs::is_directory(path, ec)) {
    ThrowInputError(path.string(), "", "exists and is not a folder");
  }
  if (fs::is_empty(path, ec)) return;
  if (!overwrite)
    ThrowInputError(path.string(), "", "folder exists and is not empty (not overwriting)");
  for (const fs::directory_entry& entry : fs::directory_iterator(path, ec)) {
    std::error_code status_ec;
    if (!entry.is_regular_file(status_ec) || LowerExtension(entry.path()) != extension) {
      ThrowInputError(path.string(), "",
                      "folder holds " + entry.path().filename().string() + ", which is not a " +
                          extension +
                          " frame file: not replacing it (choose another output folder)");
    }
  }
}

void WriteFolder(const fs::path& path, const MeshSequence& sequence, MeshFormat format,
                 const MeshWriteOptions& options) {
  const std::string extension = Extension(format);
  CheckReplaceableFolder(path, extension, options.overwrite);
  AtomicOutputDir dir(path, /*allow_replace=*/true);
  const int digits =
      std::max<int>(6, static_cast<int>(std::to_string(sequence.num_frames()).size()));
  for (int f = 0; f < sequence.num_frames(); ++f) {
    std::string number = std::to_string(f + 1);
    number.insert(0, static_cast<std::size_t>(digits) - number.size(), '0');
    const fs::path file = dir.temp_path() / (number + extension);
    std::string bytes;
    switch (format) {
      case MeshFormat::kObj:
        bytes = FormatObj(sequence.topology, sequence.frames[f]);
        break;
      case MeshFormat::kPly:
        bytes = FormatPly(sequence.topology, sequence.frames[f], options.ply_binary);
        break;
      default:
        bytes = FormatOff(sequence.topology, sequence.frames[f]);
        break;
    }
    std::ofstream out(file, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) ThrowInputError(path.string(), AtFrame(f + 1), "write failed (disk full?)");
  }
  dir.Commit();
}

}  // namespace

// ------------------------------------------------------------------------------------------
// Public API

std::string MeshFormatName(MeshFormat format) {
  switch (format) {
    case MeshFormat::kObj:
      return "obj";
    case MeshFormat::kPly:
      return "ply";
    case MeshFormat::kOff:
      return "off";
    case MeshFormat::kGltf:
      return "gltf";
    case MeshFormat::kPc2:
      return "pc2";
  }
  return "?";
}

std::optional<MeshFormat> MeshFormatFromName(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "obj") return MeshFormat::kObj;
  if (lower == "ply") return MeshFormat::kPly;
  if (lower == "off") return MeshFormat::kOff;
  if (lower == "gltf" || lower == "glb") return MeshFormat::kGltf;
  if (lower == "pc2") return MeshFormat::kPc2;
  return std::nullopt;
}

std::optional<MeshFormat> MeshFormatFromPath(const std::string& path) {
  const std::string ext = LowerExtension(fs::path(path));
  if (ext.size() < 2) return std::nullopt;
  return MeshFormatFromName(ext.substr(1));
}

std::string MeshReadOptions::Check() const {
  if (!std::isfinite(rate_hz) || rate_hz < 0.0) return "rate_hz must be a finite number >= 0";
  if (gltf_animation < -1) return "gltf_animation must be >= -1 (-1 = ignore animations)";
  if (!std::isfinite(gltf_sample_rate_hz) || gltf_sample_rate_hz < 0.0 ||
      gltf_sample_rate_hz > 1e4) {
    return "gltf_sample_rate_hz must be in [0, 10000] (0 = at the keyframes)";
  }
  if (max_sequence_coordinates <= 0) return "max_sequence_coordinates must be > 0";
  if (!base_mesh.empty()) {
    const std::optional<MeshFormat> f = MeshFormatFromPath(base_mesh);
    if (!f || !IsFrameFileFormat(*f)) return "base_mesh must be an .obj, .ply or .off file";
  }
  return "";
}

std::string MeshWriteOptions::Check() const {
  if (!std::isfinite(default_rate_hz) || default_rate_hz <= 0.0) {
    return "default_rate_hz must be a finite number > 0";
  }
  return "";
}

PolygonMesh ReadMesh(const std::string& path, std::optional<MeshFormat> format) {
  if (!format) format = MeshFormatFromPath(path);
  if (!format || !IsFrameFileFormat(*format)) {
    ThrowInputError(path, "", "not an .obj, .ply or .off mesh file (unknown extension)");
  }
  return ParseMeshBytes(internal::ReadWholeFile(path), path, *format);
}

void WriteMesh(const std::string& path, const PolygonMesh& mesh, std::optional<MeshFormat> format,
               const MeshWriteOptions& options) {
  if (!format) format = MeshFormatFromPath(path);
  if (!format || !IsFrameFileFormat(*format)) {
    ThrowInputError(path, "", "cannot write a mesh here: expected an .obj, .ply or .off file name");
  }
  if (mesh.positions.cols() == 0) ThrowInputError(path, "", "mesh has no vertices");
  const int bad = FirstNonFiniteColumn(mesh.positions);
  if (bad >= 0) {
    ThrowInputError(path, "", "vertex " + std::to_string(bad) + " has a non-finite coordinate");
  }
  ValidateTopology(mesh.topology, static_cast<int>(mesh.positions.cols()), path, "");
  std::string bytes;
  switch (*format) {
    case MeshFormat::kObj:
      bytes = FormatObj(mesh.topology, mesh.positions);
      break;
    case MeshFormat::kPly:
      bytes = FormatPly(mesh.topology, mesh.positions, options.ply_binary);
      break;
    default:
      bytes = FormatOff(mesh.topology, mesh.positions);
      break;
  }
  internal::WriteFileAtomically(path, bytes, options.overwrite);
}

MeshSequence ReadMeshSequence(const std::string& path, const MeshReadOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) ThrowInputError(path, "options", problem);
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  std::optional<PolygonMesh> base;
  if (!options.base_mesh.empty()) base = ReadMesh(options.base_mesh);

  MeshSequence sequence;
  bool has_own_rate = false;
  if (fs::is_directory(status)) {
    sequence = ReadFolder(path, options);
  } else {
    if (!fs::exists(status)) ThrowInputError(path, "", "no such file or folder");
    std::optional<MeshFormat> format = options.format ? options.format : MeshFormatFromPath(path);
    if (!format) {
      ThrowInputError(path, "",
                      "unknown mesh file extension (expected .obj, .ply, .off, .glb, .gltf, .pc2 "
                      "or a folder of frames)");
    }
    if (IsFrameFileFormat(*format)) {
      PolygonMesh mesh = ParseMeshBytes(internal::ReadWholeFile(path), path, *format);
      sequence.topology = std::move(mesh.topology);
      sequence.frames.push_back(std::move(mesh.positions));
      sequence.frame_names.push_back(fs::path(path).stem().string());
      sequence.description = "single " + MeshFormatName(*format) + " file " + path;
    } else {
      const std::string bytes = internal::ReadWholeFile(path);
      const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
      if (*format == MeshFormat::kGltf) {
        std::string base_dir = fs::path(path).parent_path().string();
        if (base_dir.empty()) base_dir = ".";
        sequence = ParseGltf(data, bytes.size(), path, options, base_dir);
        has_own_rate = true;
      } else {
        sequence = ParsePc2(data, bytes.size(), path, base ? &base->topology : nullptr);
      }
    }
  }
  if (base) ApplyBaseMesh(*base, options.base_mesh, path, &sequence);
  if (!has_own_rate && sequence.rate_hz == 0.0) sequence.rate_hz = options.rate_hz;
  ValidateMeshSequence(sequence, path);
  return sequence;
}

void WriteMeshSequence(const std::string& path, const MeshSequence& sequence, MeshFormat format,
                       const MeshWriteOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) ThrowInputError(path, "options", problem);
  ValidateMeshSequence(sequence, "mesh sequence for " + path);
  if (IsFrameFileFormat(format)) {
    WriteFolder(path, sequence, format, options);
    return;
  }
  std::string bytes;
  try {
    if (format == MeshFormat::kGltf) {
      const bool binary = LowerExtension(fs::path(path)) != ".gltf";
      bytes = FormatGltf(sequence, binary, options.default_rate_hz);
    } else {
      bytes = FormatPc2(sequence);
    }
  } catch (const InputError& e) {
    ThrowInputError(path, "", e.what());  // name the output file
  }
  internal::WriteFileAtomically(path, bytes, options.overwrite);
}

bool NaturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0;
  std::size_t j = 0;
  auto is_digit = [](char c) { return c >= '0' && c <= '9'; };
  while (i < a.size() && j < b.size()) {
    if (is_digit(a[i]) && is_digit(b[j])) {
      std::size_t ie = i;
      std::size_t je = j;
      while (ie < a.size() && is_digit(a[ie])) ++ie;
      while (je < b.size() && is_digit(b[je])) ++je;
      // Compare the numbers without leading zeros: longer is larger, else digit by digit.
      std::size_t is = i;
      std::size_t js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) {
        return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      }
      ++i;
      ++j;
    }
  }
  if (i < a.size() || j < b.size()) return a.size() - i < b.size() - j;
  return a < b;  // equal under the natural order (e.g. "01" vs "1"): keep the order total
}

}  // namespace meshsteer
