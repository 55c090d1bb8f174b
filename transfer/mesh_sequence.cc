#include "transfer/mesh_sequence.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"

namespace meshsteer {

void MeshTopology::AddFace(const int* vertices, int size) {
  face_vertices.insert(face_vertices.end(), vertices, vertices + size);
  face_offsets.push_back(static_cast<int>(face_vertices.size()));
}

void MeshTopology::AddFace(std::initializer_list<int> vertices) {
  AddFace(vertices.begin(), static_cast<int>(vertices.size()));
}

void MeshTopology::Clear() {
  face_offsets.assign(1, 0);
  face_vertices.clear();
}

bool MeshTopology::IsTriangleMesh() const {
  if (empty()) return false;
  for (int f = 0; f < num_faces(); ++f) {
    if (FaceSize(f) != 3) return false;
  }
  return true;
}

int MeshTopology::NumTriangles() const {
  long long count = 0;
  for (int f = 0; f < num_faces(); ++f) count += std::max(0, FaceSize(f) - 2);
  return static_cast<int>(count);
}

Eigen::Matrix3Xi MeshTopology::Triangles() const {
  Eigen::Matrix3Xi triangles(3, NumTriangles());
  int t = 0;
  for (int f = 0; f < num_faces(); ++f) {
    const int* v = FaceBegin(f);
    for (int k = 1; k + 1 < FaceSize(f); ++k) {
      triangles.col(t++) << v[0], v[k], v[k + 1];
    }
  }
  return triangles;
}

int MeshTopology::MaxVertexIndex() const {
  int max_index = -1;
  for (int v : face_vertices) max_index = std::max(max_index, v);
  return max_index;
}

MeshTopology MeshTopology::FromTriangles(const Eigen::Matrix3Xi& triangles) {
  MeshTopology topology;
  topology.face_vertices.reserve(3 * static_cast<std::size_t>(triangles.cols()));
  topology.face_offsets.reserve(static_cast<std::size_t>(triangles.cols()) + 1);
  for (Eigen::Index t = 0; t < triangles.cols(); ++t) {
    topology.AddFace({triangles(0, t), triangles(1, t), triangles(2, t)});
  }
  return topology;
}

int MeshSequence::num_vertices() const {
  if (!frames.empty()) return static_cast<int>(frames.front().cols());
  if (rest) return static_cast<int>(rest->cols());
  return 0;
}

const Eigen::Matrix3Xd& MeshSequence::RestOrFirstFrame() const {
  MESHSTEER_CHECK(rest || !frames.empty()) << "empty mesh sequence";
  return rest ? *rest : frames.front();
}

void ValidateTopology(const MeshTopology& topology, int num_vertices, const std::string& name,
                      const std::string& where) {
  const std::string prefix = where.empty() ? "" : where + ": ";
  if (topology.face_offsets.empty() || topology.face_offsets.front() != 0 ||
      topology.face_offsets.back() != static_cast<long long>(topology.face_vertices.size())) {
    ThrowInputError(name, where, "malformed face list (offsets do not match the indices)");
  }
  for (int f = 0; f < topology.num_faces(); ++f) {
    const int size = topology.FaceSize(f);
    if (size < 3) {
      ThrowInputError(name, prefix + "face " + std::to_string(f + 1),
                      "has " + std::to_string(size) + " vertices, expected at least 3");
    }
    const int* v = topology.FaceBegin(f);
    for (int k = 0; k < size; ++k) {
      if (v[k] < 0 || v[k] >= num_vertices) {
        ThrowInputError(name, prefix + "face " + std::to_string(f + 1),
                        "vertex index " + std::to_string(v[k]) + " (0-based) out of range, " +
                            std::to_string(num_vertices) + " vertices");
      }
    }
  }
}

int FirstNonFiniteColumn(const Eigen::Matrix3Xd& positions) {
  for (Eigen::Index v = 0; v < positions.cols(); ++v) {
    if (!std::isfinite(positions(0, v)) || !std::isfinite(positions(1, v)) ||
        !std::isfinite(positions(2, v))) {
      return static_cast<int>(v);
    }
  }
  return -1;
}

void ValidateMeshSequence(const MeshSequence& sequence, const std::string& name) {
  if (sequence.frames.empty()) ThrowInputError(name, "", "no frames");
  const Eigen::Index n = sequence.frames.front().cols();
  if (n > std::numeric_limits<int>::max()) ThrowInputError(name, "", "too many vertices");
  for (int f = 0; f < sequence.num_frames(); ++f) {
    const Eigen::Matrix3Xd& frame = sequence.frames[f];
    if (frame.cols() != n) {
      ThrowInputError(name, AtFrame(f + 1),
                      std::to_string(frame.cols()) + " vertices, expected " + std::to_string(n) +
                          " (as in frame 1)");
    }
    const int bad = FirstNonFiniteColumn(frame);
    if (bad >= 0) {
      ThrowInputError(name, AtFrame(f + 1),
                      "vertex " + std::to_string(bad) + " (0-based) has a non-finite coordinate");
    }
  }
  if (sequence.rest) {
    if (sequence.rest->cols() != n) {
      ThrowInputError(name, "rest pose",
                      std::to_string(sequence.rest->cols()) + " vertices, expected " +
                          std::to_string(n) + " (as in frame 1)");
    }
    const int bad = FirstNonFiniteColumn(*sequence.rest);
    if (bad >= 0) {
      ThrowInputError(name, "rest pose",
                      "vertex " + std::to_string(bad) + " (0-based) has a non-finite coordinate");
    }
  }
  ValidateTopology(sequence.topology, static_cast<int>(n), name, "");
  if (!sequence.frame_names.empty() && sequence.frame_names.size() != sequence.frames.size()) {
    ThrowInputError(name, "",
                    std::to_string(sequence.frame_names.size()) + " frame names for " +
                        std::to_string(sequence.frames.size()) + " frames");
  }
  if (!std::isfinite(sequence.rate_hz) || sequence.rate_hz < 0.0) {
    ThrowInputError(
        name, "",
        "frame rate " + std::to_string(sequence.rate_hz) + " Hz is not a finite number >= 0");
  }
}

double BoundingBoxDiagonal(const Eigen::Matrix3Xd& positions) {
  if (positions.cols() == 0) return 0.0;
  return (positions.rowwise().maxCoeff() - positions.rowwise().minCoeff()).norm();
}

}  // namespace meshsteer
