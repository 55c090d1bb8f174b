// Reading and writing mesh sequences and single meshes.
//
//   path                      read                                    write (WriteMeshSequence)
//   folder of .obj/.ply/.off  one frame per file, natural order         folder 000001.obj, ...
//                             (2.obj < 10.obj); every file must have     (lexical order = frame
//                             the same vertex count and the same faces   order)
//   single .obj/.ply/.off     one frame                                 WriteMesh
//   .glb / .gltf              glTF 2.0 morph-target animation (below)   .glb (binary) or .gltf
//                                                                        (JSON, embedded buffer)
//   .pc2                      point cache; topology from base_mesh      .pc2
//
// OBJ: `v x y z` and `f` lines (1-based or negative indices, a/b/c forms); everything else
// (vt, vn, groups, materials, vertex colours, `w`) is ignored. PLY: ascii, binary little and big
// endian; vertex x/y/z of any scalar type and the face list `vertex_indices` (or
// `vertex_index`); other elements and properties are skipped. OFF: ASCII [ST][C][N]OFF; extra
// per-vertex and per-face numbers (colours, normals) are ignored.
// These three are parsed by meshsteer itself, not OpenMesh: OpenMesh's importer duplicates
// vertices around non-manifold edges and drops degenerate faces, which silently breaks the
// vertex correspondence between frames (measured with OpenMesh 9.0; see transfer/mesh_io.md).
//
// glTF: the mesh driven by the chosen animation's "weights" channel (else the first mesh with a
// node). All primitives are concatenated (triangles, strips and fans become triangles; points
// and lines add vertices only). Frame k = base + sum_i w_i(t_k) * target_i, at the keyframe
// times t_k of the weights sampler (or resampled, see MeshReadOptions::gltf_sample_rate_hz),
// then transformed by the node's static world transform. Without an animation: one frame per
// morph target (base + target_i, named by the mesh's extras.targetNames), or the base alone if
// there are no targets. `rest` is the base. Node translation/rotation/scale animation and skins
// are ignored. glTF duplicates vertices where faces differ in other attributes (Horse.glb: 796
// vertices, 494 distinct positions); MeshReadOptions::gltf_weld_vertices merges them.
//
// PC2: "POINTCACHE2\0", int32 version (1), int32 numPoints, float32 startFrame, float32
// sampleRate (a step in frames, not Hz), int32 numSamples, then numSamples x numPoints x float32
// xyz; little endian. It holds no faces and no frame rate.
//
// Errors: anything malformed throws InputError naming the file and the place (line, byte
// offset, frame, accessor); no reader crashes or hangs, and none allocates more than the file
// can hold (glTF: more than MeshReadOptions::max_sequence_coordinates).
// Writers are atomic (AtomicOutputFile / AtomicOutputDir): no partial output on failure.
#ifndef MESHSTEER_TRANSFER_MESH_IO_H_
#define MESHSTEER_TRANSFER_MESH_IO_H_

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "transfer/mesh_sequence.h"

namespace meshsteer {

enum class MeshFormat { kObj, kPly, kOff, kGltf, kPc2 };

// "obj", "ply", "off", "gltf", "pc2".
std::string MeshFormatName(MeshFormat format);
// Accepts the names above and "glb".
std::optional<MeshFormat> MeshFormatFromName(const std::string& name);
// From the extension of `path` (case-insensitive; .glb and .gltf -> kGltf); nullopt if unknown.
std::optional<MeshFormat> MeshFormatFromPath(const std::string& path);

struct MeshReadOptions {
  // Format of the file, or of the frame files in a folder; default: from the extension (or, for
  // a folder, the one mesh extension present).
  std::optional<MeshFormat> format;
  // A single OBJ/PLY/OFF mesh. PC2: the topology (PC2 has none; without a base mesh a PC2 reads
  // as a point set with no faces). Every format: its positions become `rest`; its vertex count
  // must match, and so must its faces if the sequence has faces.
  std::string base_mesh;
  // Frames per second for sources that carry none (folders, single files, PC2); 0 = unknown.
  // glTF takes its rate from the keyframe times and ignores this.
  double rate_hz = 0.0;
  // glTF: index of the animation whose "weights" channel makes the frames; -1 = ignore
  // animations (one frame per morph target).
  int gltf_animation = 0;
  // glTF: 0 = one frame per keyframe of the weights sampler; > 0 = sample the animation at this
  // rate from its first to its last keyframe, interpolating as the sampler says (STEP, LINEAR,
  // CUBICSPLINE).
  double gltf_sample_rate_hz = 0.0;
  // glTF: merge vertices whose base position and every morph-target displacement are
  // bit-identical (undoes glTF's per-attribute vertex duplication).
  bool gltf_weld_vertices = false;
  // glTF: the most coordinates (frames x vertices x 3) a file may expand to; more is an
  // InputError. Resampling and morph targets let a small file ask for a huge sequence; the
  // default (2^27, 1 GiB of doubles) is far above any real data seen (Vlasic samba: 5.2e6).
  std::int64_t max_sequence_coordinates = std::int64_t{1} << 27;

  // Empty if valid, else what is wrong.
  std::string Check() const;
};

struct MeshWriteOptions {
  // PLY: binary little endian with double coordinates (exact), else ASCII with shortest
  // round-trip decimal coordinates (also exact).
  bool ply_binary = true;
  // glTF keyframe spacing when the sequence's rate is unknown (rate_hz == 0).
  double default_rate_hz = 30.0;
  // Folder outputs: replace an existing folder if it holds only files of the format written
  // (a previous output); never a folder holding anything else. Files: replace an existing file.
  bool overwrite = false;

  std::string Check() const;
};

// Reads a mesh sequence from a folder of frame files or a single file (see the table above).
// Validated: the result satisfies ValidateMeshSequence.
MeshSequence ReadMeshSequence(const std::string& path, const MeshReadOptions& options = {});

// Writes `sequence` (validated first). kObj/kPly/kOff: `path` is a folder that receives
// 000001.EXT, 000002.EXT, ... (at least 6 digits). kGltf: .glb (binary) unless `path` ends in
// .gltf (JSON with the buffer embedded as a data: URI); the base mesh is the rest pose (or frame
// 0), one morph target per frame (its displacement from the base), an animation with one
// keyframe per frame (one-hot weights, LINEAR, times k / rate_hz); no normals (viewers then
// shade flat); polygons are fan-triangulated. kPc2: float32 positions, startFrame 0,
// sampleRate 1. Precision: OBJ/PLY/OFF exact (shortest round-trip decimals / doubles), glTF and
// PC2 float32.
void WriteMeshSequence(const std::string& path, const MeshSequence& sequence, MeshFormat format,
                       const MeshWriteOptions& options = {});

// Single OBJ/PLY/OFF files (format from the extension unless given).
PolygonMesh ReadMesh(const std::string& path, std::optional<MeshFormat> format = std::nullopt);
void WriteMesh(const std::string& path, const PolygonMesh& mesh,
               std::optional<MeshFormat> format = std::nullopt,
               const MeshWriteOptions& options = {});

// From memory (tests, fuzzing); `name` stands for the file in error messages. The results are
// validated like the file readers' (faces in range, coordinates finite, >= 1 vertex).
PolygonMesh ParseObj(const std::uint8_t* data, std::size_t size, const std::string& name);
PolygonMesh ParsePly(const std::uint8_t* data, std::size_t size, const std::string& name);
PolygonMesh ParseOff(const std::uint8_t* data, std::size_t size, const std::string& name);
// GLB or JSON glTF. External buffer files are resolved against `base_dir`; with an empty
// base_dir they are refused (InputError).
MeshSequence ParseGltf(const std::uint8_t* data, std::size_t size, const std::string& name,
                       const MeshReadOptions& options = {}, const std::string& base_dir = "");
// `topology` may be null (point set); its indices must fit the file's numPoints.
MeshSequence ParsePc2(const std::uint8_t* data, std::size_t size, const std::string& name,
                      const MeshTopology* topology = nullptr);

// File contents as the writers produce them (no validation beyond what the format needs).
std::string FormatObj(const MeshTopology& topology, const Eigen::Matrix3Xd& positions);
std::string FormatPly(const MeshTopology& topology, const Eigen::Matrix3Xd& positions, bool binary);
std::string FormatOff(const MeshTopology& topology, const Eigen::Matrix3Xd& positions);
// `binary`: GLB, else glTF JSON with a data: URI buffer.
std::string FormatGltf(const MeshSequence& sequence, bool binary, double default_rate_hz);
std::string FormatPc2(const MeshSequence& sequence);

// "Natural" file name order: runs of digits compare by numeric value, so "2.obj" < "10.obj"
// and "frame9" < "frame10"; otherwise byte order. Ties (e.g. "01" vs "1") fall back to plain
// string order so the order is total.
bool NaturalLess(const std::string& a, const std::string& b);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_MESH_IO_H_
