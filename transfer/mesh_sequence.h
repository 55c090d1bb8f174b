// Mesh sequences: one fixed topology (polygon faces) and a list of frames of vertex positions.
//
// Conventions used throughout transfer/:
// - Vertex positions are Eigen::Matrix3Xd, 3 x N, column v = vertex v (0-based), in the units
//   of the file they came from (usually metres; the three.js horse is in centimetre-like units).
//   No axis conversion is ever applied: what the file says is what you get.
// - Faces are polygons listing 0-based vertex indices in the file's order (counter-clockwise
//   seen from outside for OBJ/PLY/OFF/glTF). Polygons are kept as they are (a quad stays a quad);
//   MeshTopology::Triangles() fan-triangulates when triangles are needed.
#ifndef MESHSTEER_TRANSFER_MESH_SEQUENCE_H_
#define MESHSTEER_TRANSFER_MESH_SEQUENCE_H_

#include <Eigen/Core>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

namespace meshsteer {

// Polygon faces, stored flat: face f uses the vertex indices
// face_vertices[face_offsets[f]] ... face_vertices[face_offsets[f + 1] - 1].
// A MeshTopology with no faces is allowed (a point set, e.g. a PC2 file read without a base mesh).
struct MeshTopology {
  std::vector<int> face_offsets{0};  // num_faces() + 1 entries, first 0, non-decreasing
  std::vector<int> face_vertices;    // 0-based vertex indices

  int num_faces() const { return static_cast<int>(face_offsets.size()) - 1; }
  bool empty() const { return num_faces() == 0; }
  int FaceSize(int f) const { return face_offsets[f + 1] - face_offsets[f]; }
  const int* FaceBegin(int f) const { return face_vertices.data() + face_offsets[f]; }
  int FaceVertex(int f, int k) const { return face_vertices[face_offsets[f] + k]; }

  void AddFace(const int* vertices, int size);
  void AddFace(std::initializer_list<int> vertices);
  void Clear();

  // True if every face has exactly 3 vertices (and there is at least one face).
  bool IsTriangleMesh() const;
  // Number of triangles Triangles() returns: sum over faces of (size - 2).
  int NumTriangles() const;
  // Fan triangulation: face (v0 v1 ... vk) -> (v0 v1 v2), (v0 v2 v3), ...; 3 x T, column t is
  // triangle t (0-based vertex indices), faces in order. Fine for the convex, planar-ish
  // polygons of scanned and modelled meshes; not a general polygon triangulator.
  Eigen::Matrix3Xi Triangles() const;
  // Largest vertex index used, -1 if there are no faces.
  int MaxVertexIndex() const;

  // Builds a triangle topology from 3 x T indices.
  static MeshTopology FromTriangles(const Eigen::Matrix3Xi& triangles);

  bool operator==(const MeshTopology& other) const {
    return face_offsets == other.face_offsets && face_vertices == other.face_vertices;
  }
  bool operator!=(const MeshTopology& other) const { return !(*this == other); }
};

// One polygon mesh (one OBJ/PLY/OFF file).
struct PolygonMesh {
  MeshTopology topology;
  Eigen::Matrix3Xd positions;  // 3 x N, column v = vertex v, file units
};

// An animated mesh: every frame has the same vertices (same count, same meaning) and faces.
// Invariants (checked by ValidateMeshSequence, which every reader and writer calls):
// at least one frame; all frames (and `rest`, if set) are 3 x N with the same N; all
// coordinates finite; every face has >= 3 vertices, all indices in [0, N); frame_names empty
// or one per frame; rate_hz finite and >= 0.
struct MeshSequence {
  MeshTopology topology;
  std::vector<Eigen::Matrix3Xd> frames;  // each 3 x N, column v = vertex v, file units
  double rate_hz = 0.0;                  // frames per second; 0 = unknown
  // Rest (base / bind / reference) pose if the source had one: glTF base positions, or
  // MeshReadOptions::base_mesh. 3 x N like the frames.
  std::optional<Eigen::Matrix3Xd> rest;
  std::vector<std::string> frame_names;  // empty, or one per frame (e.g. the OBJ file stems)
  // One or two human-readable lines on where the data came from and what was seen there
  // (e.g. "glTF: 796 vertices (494 distinct positions), 15 morph targets, ..."), for `info`.
  std::string description;

  int num_frames() const { return static_cast<int>(frames.size()); }
  // N: columns of the first frame (or of the rest pose if there are no frames).
  int num_vertices() const;
  // The rest pose if set, else frame 0. Requires at least one of them.
  const Eigen::Matrix3Xd& RestOrFirstFrame() const;
};

// Throws InputError("NAME: WHERE: ...") if `topology` has a face with fewer than 3 vertices or an
// index outside [0, num_vertices), or malformed offsets. `where` may be empty.
void ValidateTopology(const MeshTopology& topology, int num_vertices, const std::string& name,
                      const std::string& where);

// Throws InputError naming `name` and the offending frame ("frame 7", 1-based) or face if
// `sequence` breaks one of the invariants listed at MeshSequence.
void ValidateMeshSequence(const MeshSequence& sequence, const std::string& name);

// Index of the first column with a non-finite coordinate, or -1 if all are finite.
int FirstNonFiniteColumn(const Eigen::Matrix3Xd& positions);

// Length of the diagonal of the axis-aligned bounding box of the columns (0 if empty), in the
// units of `positions`. The evaluation's normaliser d is this on the rest pose.
double BoundingBoxDiagonal(const Eigen::Matrix3Xd& positions);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_MESH_SEQUENCE_H_
