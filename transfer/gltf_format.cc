// glTF 2.0 morph-target animations: read with tinygltf (compiled here, images not decoded),
// written by hand (GLB or JSON with an embedded buffer) with nlohmann::json.
//
// tinygltf parses the JSON and loads buffers; it does not check accessors against their
// buffers, so every accessor, buffer view and index is bounds-checked here before use.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "core/error.h"
#include "transfer/mesh_io.h"
#include "transfer/mesh_io_internal.h"

namespace meshsteer {
namespace {

// Limits that keep hostile files from asking for absurd allocations. Accessors backed by a
// buffer are bounded by the buffer's bytes; these bound what is not.
constexpr std::size_t kMaxZeroFilledElements = std::size_t{1} << 22;  // accessor without data
constexpr int kMaxJsonDepth = 64;

// ------------------------------------------------------------------------------------------
// tinygltf callbacks: no image decoding; external files only when a folder is given.

bool SkipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
               const unsigned char*, int, void*) {
  return true;
}

struct FileAccess {
  bool allowed = false;
  std::string refused;  // the first external file refused, for the error message
};

bool FileExistsCallback(const std::string& path, void* user_data) {
  auto* access = static_cast<FileAccess*>(user_data);
  if (!access->allowed) {
    if (access->refused.empty()) access->refused = path;
    return false;
  }
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

std::string ExpandFilePathCallback(const std::string& path, void*) { return path; }

bool ReadWholeFileCallback(std::vector<unsigned char>* out, std::string* err,
                           const std::string& path, void* user_data) {
  auto* access = static_cast<FileAccess*>(user_data);
  if (!access->allowed) {
    if (err) *err += "external file refused: " + path + "\n";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (err) *err += "cannot open " + path + "\n";
    return false;
  }
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0 || size > std::numeric_limits<std::int32_t>::max()) {
    if (err) *err += "cannot read " + path + " (size)\n";
    return false;
  }
  out->resize(static_cast<std::size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(out->data()), size)) {
    if (err) *err += "read failed: " + path + "\n";
    return false;
  }
  return true;
}

bool WriteWholeFileCallback(std::string* err, const std::string&, const std::vector<unsigned char>&,
                            void*) {
  if (err) *err += "writing is disabled\n";
  return false;
}

std::uint32_t LoadU32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

// Nesting depth of JSON text (outside strings) must stay small: tinygltf converts `extras`
// recursively, so deep nesting would overflow the stack.
void CheckJsonDepth(const char* text, std::size_t size, std::size_t offset,
                    const std::string& name) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < size; ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) {
        ThrowInputError(name, AtByte(offset + i),
                        "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

std::string FirstLine(const std::string& text) {
  std::string line = text.substr(0, text.find('\n'));
  return internal::Excerpt(line, 160);
}

// ------------------------------------------------------------------------------------------
// Bounds-checked accessor reading

int NumComponents(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT2:
      return 4;
    case TINYGLTF_TYPE_MAT3:
      return 9;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

int ComponentSize(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

const char* TypeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    default:
      return "a matrix or unknown type";
  }
}

// One component, little endian; normalized integers map to [0, 1] or [-1, 1] (glTF rules).
double DecodeComponent(const std::uint8_t* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const auto v = static_cast<std::int8_t>(p[0]);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      const auto v = static_cast<std::int16_t>(p[0] | (p[1] << 8));
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      const auto v = static_cast<std::uint16_t>(p[0] | (p[1] << 8));
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return LoadU32(p);
    case TINYGLTF_COMPONENT_TYPE_INT:
      return static_cast<std::int32_t>(LoadU32(p));
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      const std::uint32_t u = LoadU32(p);
      float f;
      std::memcpy(&f, &u, 4);
      return f;
    }
    default:
      return 0.0;
  }
}

class AccessorReader {
 public:
  AccessorReader(const tinygltf::Model& model, const std::string& name)
      : model_(model), name_(name) {}

  // Accessor `index` as doubles, count x components, row-major. `allowed` lists the component
  // types accepted; integer types are normalized if `normalize_ints` (and then must be flagged
  // normalized in the file).
  std::vector<double> Read(int index, int type, const std::vector<int>& allowed,
                           bool normalize_ints, const std::string& what) const {
    const std::string where = "accessor " + std::to_string(index) + " (" + what + ")";
    if (index < 0 || index >= static_cast<int>(model_.accessors.size())) {
      ThrowInputError(
          name_, where,
          "no such accessor (" + std::to_string(model_.accessors.size()) + " in the file)");
    }
    const tinygltf::Accessor& accessor = model_.accessors[index];
    if (accessor.type != type) {
      ThrowInputError(
          name_, where,
          std::string("has type ") + TypeName(accessor.type) + ", expected " + TypeName(type));
    }
    if (std::find(allowed.begin(), allowed.end(), accessor.componentType) == allowed.end()) {
      ThrowInputError(name_, where,
                      "unsupported component type " + std::to_string(accessor.componentType));
    }
    const bool is_float = accessor.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
    if (!is_float && normalize_ints && !accessor.normalized) {
      ThrowInputError(name_, where, "integer data must be normalized here");
    }
    const bool normalized = !is_float && normalize_ints;
    const std::size_t components = static_cast<std::size_t>(NumComponents(type));
    const std::size_t element_size = components * ComponentSize(accessor.componentType);
    const std::size_t count = accessor.count;
    std::vector<double> values;
    if (accessor.bufferView >= 0) {
      const auto [data, stride] =
          View(accessor.bufferView, accessor.byteOffset, count, element_size, true, where);
      values.resize(count * components);
      for (std::size_t i = 0; i < count; ++i) {
        for (std::size_t c = 0; c < components; ++c) {
          values[i * components + c] =
              DecodeComponent(data + i * stride + c * ComponentSize(accessor.componentType),
                              accessor.componentType, normalized);
        }
      }
    } else {
      if (count > kMaxZeroFilledElements) {
        ThrowInputError(name_, where,
                        std::to_string(count) + " elements without a buffer view (too many)");
      }
      values.assign(count * components, 0.0);
    }
    if (accessor.sparse.isSparse)
      ApplySparse(accessor, components, element_size, normalized, where, &values);
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) {
        ThrowInputError(name_, where,
                        "element " + std::to_string(i / components) + " is not finite");
      }
    }
    return values;
  }

 private:
  struct Strided {
    const std::uint8_t* data;
    std::size_t stride;
  };

  // `count` elements of `element_size` bytes at `byte_offset` in buffer view `view_index`.
  Strided View(int view_index, std::size_t byte_offset, std::size_t count, std::size_t element_size,
               bool use_stride, const std::string& where) const {
    if (view_index < 0 || view_index >= static_cast<int>(model_.bufferViews.size())) {
      ThrowInputError(name_, where,
                      "buffer view " + std::to_string(view_index) + " does not exist");
    }
    const tinygltf::BufferView& view = model_.bufferViews[view_index];
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model_.buffers.size())) {
      ThrowInputError(name_, where,
                      "buffer view " + std::to_string(view_index) + " refers to missing buffer " +
                          std::to_string(view.buffer));
    }
    const std::vector<unsigned char>& buffer = model_.buffers[view.buffer].data;
    if (view.byteOffset > buffer.size() || view.byteLength > buffer.size() - view.byteOffset) {
      ThrowInputError(name_, where,
                      "buffer view " + std::to_string(view_index) + " (bytes " +
                          std::to_string(view.byteOffset) + " + " +
                          std::to_string(view.byteLength) + ") exceeds buffer " +
                          std::to_string(view.buffer) + " of " + std::to_string(buffer.size()) +
                          " bytes");
    }
    std::size_t stride = element_size;
    if (use_stride && view.byteStride != 0) {
      if (view.byteStride < element_size || view.byteStride > 252) {
        ThrowInputError(name_, where,
                        "byteStride " + std::to_string(view.byteStride) +
                            " does not fit elements of " + std::to_string(element_size) + " bytes");
      }
      stride = view.byteStride;
    }
    const std::uint8_t* base = buffer.data() + view.byteOffset;
    if (count == 0) return {base, stride};
    // byte_offset + stride * (count - 1) + element_size <= byteLength, without overflow.
    const std::size_t length = view.byteLength;
    if (byte_offset > length || element_size > length - byte_offset ||
        (count - 1) > (length - byte_offset - element_size) / stride) {
      ThrowInputError(name_, where,
                      std::to_string(count) + " elements of " + std::to_string(element_size) +
                          " bytes (stride " + std::to_string(stride) + ") from byte " +
                          std::to_string(byte_offset) + " do not fit in buffer view " +
                          std::to_string(view_index) + " of " + std::to_string(length) + " bytes");
    }
    return {base + byte_offset, stride};
  }

  void ApplySparse(const tinygltf::Accessor& accessor, std::size_t components,
                   std::size_t element_size, bool normalized, const std::string& where,
                   std::vector<double>* values) const {
    const auto& sparse = accessor.sparse;
    if (sparse.count <= 0 || static_cast<std::size_t>(sparse.count) > accessor.count) {
      ThrowInputError(name_, where,
                      "sparse count " + std::to_string(sparse.count) + " outside [1, " +
                          std::to_string(accessor.count) + "]");
    }
    const int index_type = sparse.indices.componentType;
    if (index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
      ThrowInputError(name_, where, "sparse indices of an unsupported type");
    }
    if (sparse.indices.byteOffset < 0 || sparse.values.byteOffset < 0) {
      ThrowInputError(name_, where, "negative sparse byteOffset");
    }
    const std::size_t n = static_cast<std::size_t>(sparse.count);
    const Strided indices = View(sparse.indices.bufferView, sparse.indices.byteOffset, n,
                                 ComponentSize(index_type), false, where + " sparse indices");
    const Strided data = View(sparse.values.bufferView, sparse.values.byteOffset, n, element_size,
                              false, where + " sparse values");
    const int component_size = ComponentSize(accessor.componentType);
    for (std::size_t i = 0; i < n; ++i) {
      const double target = DecodeComponent(indices.data + i * indices.stride, index_type, false);
      if (!(target >= 0 && target < static_cast<double>(accessor.count))) {
        ThrowInputError(name_, where, "sparse index " + std::to_string(target) + " out of range");
      }
      const std::size_t row = static_cast<std::size_t>(target);
      for (std::size_t c = 0; c < components; ++c) {
        (*values)[row * components + c] = DecodeComponent(
            data.data + i * data.stride + c * component_size, accessor.componentType, normalized);
      }
    }
  }

  const tinygltf::Model& model_;
  const std::string& name_;
};

// ------------------------------------------------------------------------------------------
// Geometry of one glTF mesh: all primitives concatenated.

struct Geometry {
  std::vector<double> base;                  // 3 x N, column-major (x y z per vertex)
  std::vector<std::vector<double>> targets;  // per morph target, 3 x N displacements
  MeshTopology topology;
  int num_vertices = 0;
  int skipped_primitives = 0;  // points / lines: vertices without faces
};

// `max_coordinates` bounds what the mesh may expand to: (1 + targets) x vertices x 3 values and
// the face indices (primitives may share accessors, so the file size alone bounds nothing).
Geometry LoadGeometry(const tinygltf::Model& model, int mesh_index, const std::string& name,
                      std::size_t max_coordinates) {
  const AccessorReader reader(model, name);
  const tinygltf::Mesh& mesh = model.meshes[mesh_index];
  const std::string mesh_where = "mesh " + std::to_string(mesh_index);
  if (mesh.primitives.empty()) ThrowInputError(name, mesh_where, "has no primitives");
  Geometry g;
  const std::size_t num_targets = mesh.primitives.front().targets.size();
  g.targets.resize(num_targets);
  const std::vector<int> kFloat = {TINYGLTF_COMPONENT_TYPE_FLOAT};
  const std::vector<int> kIndexTypes = {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                        TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                        TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT};
  std::vector<int> face;
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const tinygltf::Primitive& primitive = mesh.primitives[p];
    const std::string where = mesh_where + " primitive " + std::to_string(p);
    const auto position = primitive.attributes.find("POSITION");
    if (position == primitive.attributes.end()) {
      ThrowInputError(name, where, "has no POSITION attribute");
    }
    const std::vector<double> xyz =
        reader.Read(position->second, TINYGLTF_TYPE_VEC3, kFloat, false, where + " POSITION");
    const std::size_t n = xyz.size() / 3;
    const std::size_t total = n + static_cast<std::size_t>(g.num_vertices);
    if (total > max_coordinates / (3 * (1 + num_targets)) ||
        g.topology.face_vertices.size() > max_coordinates) {
      ThrowInputError(name, where,
                      std::to_string(total) + " vertices with " + std::to_string(num_targets) +
                          " morph targets: more than max_sequence_coordinates allows");
    }
    if (n + g.num_vertices > static_cast<std::size_t>(std::numeric_limits<int>::max() / 4)) {
      ThrowInputError(name, where, "too many vertices");
    }
    const int offset = g.num_vertices;
    if (primitive.targets.size() != num_targets) {
      ThrowInputError(name, where,
                      std::to_string(primitive.targets.size()) +
                          " morph targets, but primitive 0 has " + std::to_string(num_targets) +
                          " (glTF requires the same number)");
    }
    for (std::size_t t = 0; t < num_targets; ++t) {
      const auto target = primitive.targets[t].find("POSITION");
      if (target == primitive.targets[t].end()) {
        g.targets[t].resize(g.targets[t].size() + 3 * n, 0.0);  // no displacement
        continue;
      }
      const std::vector<double> d =
          reader.Read(target->second, TINYGLTF_TYPE_VEC3, kFloat, false,
                      where + " morph target " + std::to_string(t) + " POSITION");
      if (d.size() != xyz.size()) {
        ThrowInputError(name, where,
                        "morph target " + std::to_string(t) + " has " +
                            std::to_string(d.size() / 3) + " positions, expected " +
                            std::to_string(n));
      }
      g.targets[t].insert(g.targets[t].end(), d.begin(), d.end());
    }
    g.base.insert(g.base.end(), xyz.begin(), xyz.end());
    g.num_vertices += static_cast<int>(n);

    std::vector<std::uint32_t> indices;
    if (primitive.indices >= 0) {
      const std::vector<double> raw = reader.Read(primitive.indices, TINYGLTF_TYPE_SCALAR,
                                                  kIndexTypes, false, where + " indices");
      indices.reserve(raw.size());
      for (std::size_t i = 0; i < raw.size(); ++i) {
        if (raw[i] >= static_cast<double>(n)) {
          ThrowInputError(name, where,
                          "index " + std::to_string(i) + " is " +
                              std::to_string(static_cast<std::uint64_t>(raw[i])) +
                              ", but the primitive has " + std::to_string(n) + " vertices");
        }
        indices.push_back(static_cast<std::uint32_t>(raw[i]));
      }
    } else {
      indices.resize(n);
      std::iota(indices.begin(), indices.end(), 0u);
    }
    const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
    auto add = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      face = {offset + static_cast<int>(a), offset + static_cast<int>(b),
              offset + static_cast<int>(c)};
      g.topology.AddFace(face.data(), 3);
    };
    const std::size_t m = indices.size();
    switch (mode) {
      case TINYGLTF_MODE_TRIANGLES:
        if (m % 3 != 0) {
          ThrowInputError(name, where,
                          std::to_string(m) + " triangle indices, not a multiple of 3");
        }
        for (std::size_t i = 0; i + 2 < m; i += 3) add(indices[i], indices[i + 1], indices[i + 2]);
        break;
      case TINYGLTF_MODE_TRIANGLE_STRIP:
        for (std::size_t i = 0; i + 2 < m; ++i) {
          if (i % 2 == 0) {
            add(indices[i], indices[i + 1], indices[i + 2]);
          } else {
            add(indices[i], indices[i + 2], indices[i + 1]);
          }
        }
        break;
      case TINYGLTF_MODE_TRIANGLE_FAN:
        for (std::size_t i = 0; i + 2 < m; ++i) add(indices[i + 1], indices[i + 2], indices[0]);
        break;
      case TINYGLTF_MODE_POINTS:
      case TINYGLTF_MODE_LINE:
      case TINYGLTF_MODE_LINE_LOOP:
      case TINYGLTF_MODE_LINE_STRIP:
        ++g.skipped_primitives;
        break;
      default:
        ThrowInputError(name, where, "unknown primitive mode " + std::to_string(mode));
    }
  }
  if (g.num_vertices == 0) ThrowInputError(name, mesh_where, "has no vertices");
  return g;
}

// Merges vertices whose base position and all displacements are bit-identical; keeps the order
// of first occurrence.
void WeldVertices(Geometry* g) {
  const int n = g->num_vertices;
  const std::size_t key_length = 3 * (1 + g->targets.size());
  std::vector<double> keys(key_length * n);
  for (int v = 0; v < n; ++v) {
    double* k = &keys[key_length * v];
    for (int c = 0; c < 3; ++c) k[c] = g->base[3 * v + c];
    for (std::size_t t = 0; t < g->targets.size(); ++t) {
      for (int c = 0; c < 3; ++c) k[3 * (t + 1) + c] = g->targets[t][3 * v + c];
    }
  }
  auto compare = [&](int a, int b) {
    return std::memcmp(&keys[key_length * a], &keys[key_length * b], key_length * sizeof(double));
  };
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return compare(a, b) < 0; });
  std::vector<int> representative(n);  // first occurrence of each vertex's key
  for (int i = 0; i < n;) {
    int j = i;
    while (j < n && compare(order[i], order[j]) == 0) ++j;
    for (int k = i; k < j; ++k) representative[order[k]] = order[i];  // stable: smallest index
    i = j;
  }
  std::vector<int> new_index(n, -1);
  int count = 0;
  for (int v = 0; v < n; ++v) {
    if (representative[v] == v) new_index[v] = count++;
  }
  auto compact = [&](const std::vector<double>& values) {
    std::vector<double> out(3 * static_cast<std::size_t>(count));
    for (int v = 0; v < n; ++v) {
      if (new_index[v] >= 0) {
        for (int c = 0; c < 3; ++c) out[3 * new_index[v] + c] = values[3 * v + c];
      }
    }
    return out;
  };
  g->base = compact(g->base);
  for (auto& target : g->targets) target = compact(target);
  for (int& index : g->topology.face_vertices) index = new_index[representative[index]];
  g->num_vertices = count;
}

int CountDistinctPositions(const std::vector<double>& xyz) {
  const int n = static_cast<int>(xyz.size() / 3);
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto cmp = [&](int a, int b) {
    return std::memcmp(&xyz[3 * a], &xyz[3 * b], 3 * sizeof(double));
  };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return cmp(a, b) < 0; });
  int distinct = 0;
  for (int i = 0; i < n; ++i) {
    if (i == 0 || cmp(order[i - 1], order[i]) != 0) ++distinct;
  }
  return distinct;
}

// World transform of node `node` (static: node animation is not applied). Cycles in the node
// graph are an InputError.
Eigen::Affine3d NodeWorldTransform(const tinygltf::Model& model, int node,
                                   const std::string& name) {
  const int num_nodes = static_cast<int>(model.nodes.size());
  std::vector<int> parent(num_nodes, -1);
  for (int i = 0; i < num_nodes; ++i) {
    for (int child : model.nodes[i].children) {
      if (child >= 0 && child < num_nodes) parent[child] = i;
    }
  }
  Eigen::Affine3d world = Eigen::Affine3d::Identity();
  int steps = 0;
  for (int i = node; i >= 0; i = parent[i]) {
    if (++steps > num_nodes)
      ThrowInputError(name, "node " + std::to_string(node), "node hierarchy has a cycle");
    const tinygltf::Node& n = model.nodes[i];
    Eigen::Affine3d local = Eigen::Affine3d::Identity();
    if (n.matrix.size() == 16) {
      Eigen::Matrix4d m;
      for (int k = 0; k < 16; ++k) m(k % 4, k / 4) = n.matrix[k];  // column-major
      local.matrix() = m;
    } else {
      if (n.translation.size() == 3) {
        local.translate(Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]));
      }
      if (n.rotation.size() == 4) {
        Eigen::Quaterniond q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
        if (!(q.norm() > 0))
          ThrowInputError(name, "node " + std::to_string(i), "zero rotation quaternion");
        local.rotate(q.normalized());
      }
      if (n.scale.size() == 3) local.scale(Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]));
    }
    if (!local.matrix().allFinite()) {
      ThrowInputError(name, "node " + std::to_string(i), "transform is not finite");
    }
    world = local * world;
  }
  return world;
}

// Samples a weights animation sampler.
class WeightsTrack {
 public:
  WeightsTrack(std::vector<double> times, std::vector<double> values, int num_targets, bool cubic,
               bool step)
      : times_(std::move(times)),
        values_(std::move(values)),
        n_(num_targets),
        cubic_(cubic),
        step_(step) {}

  std::size_t num_keys() const { return times_.size(); }
  const std::vector<double>& times() const { return times_; }

  // Weights at keyframe k.
  void AtKey(std::size_t k, double* w) const {
    for (int i = 0; i < n_; ++i) w[i] = Value(k, i);
  }

  void At(double t, double* w) const {
    const std::size_t last = times_.size() - 1;
    if (t <= times_.front()) return AtKey(0, w);
    if (t >= times_.back()) return AtKey(last, w);
    const std::size_t k1 = static_cast<std::size_t>(
        std::upper_bound(times_.begin(), times_.end(), t) - times_.begin());
    const std::size_t k = k1 - 1;
    const double dt = times_[k1] - times_[k];
    if (step_ || !(dt > 0)) return AtKey(step_ ? k : k1, w);
    const double s = (t - times_[k]) / dt;
    for (int i = 0; i < n_; ++i) {
      if (!cubic_) {
        w[i] = (1 - s) * Value(k, i) + s * Value(k1, i);
      } else {
        const double s2 = s * s;
        const double s3 = s2 * s;
        const double out_tangent = values_[k * 3 * n_ + 2 * n_ + i];
        const double in_tangent = values_[k1 * 3 * n_ + i];
        w[i] = (2 * s3 - 3 * s2 + 1) * Value(k, i) + (s3 - 2 * s2 + s) * dt * out_tangent +
               (-2 * s3 + 3 * s2) * Value(k1, i) + (s3 - s2) * dt * in_tangent;
      }
    }
  }

 private:
  double Value(std::size_t k, int i) const {
    return cubic_ ? values_[k * 3 * n_ + n_ + i] : values_[k * n_ + i];
  }

  std::vector<double> times_;
  std::vector<double> values_;
  int n_;
  bool cubic_;
  bool step_;
};

std::string Number(double value) {
  std::string s;
  internal::AppendShortestDouble(&s, value);
  return s;
}

// Frames per second of uniformly spaced times (0 if not uniform or fewer than two).
double UniformRate(const std::vector<double>& times) {
  if (times.size() < 2) return 0.0;
  const double span = times.back() - times.front();
  if (!(span > 0)) return 0.0;
  const double dt = span / static_cast<double>(times.size() - 1);
  for (std::size_t k = 1; k < times.size(); ++k) {
    if (std::abs(times[k] - times[k - 1] - dt) > 1e-3 * dt) return 0.0;
  }
  const double rate = 1.0 / dt;
  const double rounded = std::round(rate);
  // Keyframe times are float32: snap rates within float noise of an integer.
  return (rounded > 0 && std::abs(rate - rounded) < 1e-5 * rate) ? rounded : rate;
}

}  // namespace

MeshSequence ParseGltf(const std::uint8_t* data, std::size_t size, const std::string& name,
                       const MeshReadOptions& options, const std::string& base_dir) {
  const std::string problem = options.Check();
  if (!problem.empty()) ThrowInputError(name, "options", problem);
  if (size > std::numeric_limits<std::uint32_t>::max()) {
    ThrowInputError(name, "", "larger than 4 GiB, which glTF cannot be");
  }
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  if (binary) {
    // GLB header and JSON chunk header, checked here for clear messages.
    if (size < 20) ThrowInputError(name, AtByte(size), "GLB file shorter than its 20-byte header");
    const std::uint32_t version = LoadU32(data + 4);
    const std::uint32_t length = LoadU32(data + 8);
    const std::uint32_t json_length = LoadU32(data + 12);
    if (version != 2) {
      ThrowInputError(name, AtByte(4), "GLB version " + std::to_string(version) + ", expected 2");
    }
    if (length < 20) {
      ThrowInputError(
          name, AtByte(8),
          "GLB header says " + std::to_string(length) + " bytes, less than the 20-byte header");
    }
    if (length > size) {
      ThrowInputError(name, AtByte(8),
                      "GLB header says " + std::to_string(length) + " bytes, the file has " +
                          std::to_string(size) + " (truncated?)");
    }
    if (LoadU32(data + 16) != 0x4E4F534Au)
      ThrowInputError(name, AtByte(16), "first GLB chunk is not JSON");
    if (json_length > length - 20) {
      ThrowInputError(name, AtByte(12),
                      "JSON chunk of " + std::to_string(json_length) + " bytes exceeds the file");
    }
    CheckJsonDepth(internal::AsChars(data) + 20, json_length, 20, name);
  } else {
    CheckJsonDepth(internal::AsChars(data), size, 0, name);
  }

  FileAccess access;
  access.allowed = !base_dir.empty();
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(SkipImage, nullptr);
  loader.SetFsCallbacks({FileExistsCallback, ExpandFilePathCallback, ReadWholeFileCallback,
                         WriteWholeFileCallback, &access});
  tinygltf::Model model;
  std::string err;
  std::string warn;
  bool ok = false;
  try {
    if (binary) {
      ok = loader.LoadBinaryFromMemory(&model, &err, &warn, data, static_cast<unsigned int>(size),
                                       base_dir);
    } else {
      ok = loader.LoadASCIIFromString(&model, &err, &warn, internal::AsChars(data),
                                      static_cast<unsigned int>(size), base_dir);
    }
  } catch (const std::exception& e) {
    ThrowInputError(name, "", std::string("glTF parser failed: ") + e.what());
  }
  if (!ok) {
    std::string message = "not a valid glTF 2.0 file: " + FirstLine(err.empty() ? warn : err);
    if (!access.refused.empty()) {
      message += " (external file '" + access.refused +
                 "' refused: reading from memory, no folder to resolve it in)";
    }
    ThrowInputError(name, "", message);
  }
  for (const std::string& extension : model.extensionsRequired) {
    if (extension == "KHR_draco_mesh_compression" || extension == "EXT_meshopt_compression" ||
        extension == "KHR_mesh_quantization") {
      ThrowInputError(name, "", "requires extension " + extension + ", which is not supported");
    }
  }
  if (model.meshes.empty()) ThrowInputError(name, "", "no meshes");

  // Which mesh, node and weights channel.
  int mesh_index = -1;
  int node_index = -1;
  const tinygltf::AnimationSampler* sampler = nullptr;
  std::string animation_text;
  if (options.gltf_animation >= 0 && !model.animations.empty()) {
    if (options.gltf_animation >= static_cast<int>(model.animations.size())) {
      ThrowInputError(name, "options",
                      "animation " + std::to_string(options.gltf_animation) +
                          " requested, the file has " + std::to_string(model.animations.size()));
    }
    const tinygltf::Animation& animation = model.animations[options.gltf_animation];
    const std::string where = "animation " + std::to_string(options.gltf_animation);
    for (const tinygltf::AnimationChannel& channel : animation.channels) {
      if (channel.target_path != "weights") continue;
      if (channel.sampler < 0 || channel.sampler >= static_cast<int>(animation.samplers.size())) {
        ThrowInputError(name, where,
                        "weights channel uses missing sampler " + std::to_string(channel.sampler));
      }
      if (channel.target_node < 0 || channel.target_node >= static_cast<int>(model.nodes.size())) {
        ThrowInputError(
            name, where,
            "weights channel targets missing node " + std::to_string(channel.target_node));
      }
      const int mesh = model.nodes[channel.target_node].mesh;
      if (mesh < 0 || mesh >= static_cast<int>(model.meshes.size())) {
        ThrowInputError(name, where,
                        "weights channel targets node " + std::to_string(channel.target_node) +
                            ", which has no mesh");
      }
      mesh_index = mesh;
      node_index = channel.target_node;
      sampler = &animation.samplers[channel.sampler];
      animation_text = "animation '" + animation.name + "' weights channel";
      break;
    }
    if (sampler == nullptr) animation_text = where + " has no weights channel (ignored)";
  }
  if (mesh_index < 0) {
    for (int i = 0; i < static_cast<int>(model.nodes.size()); ++i) {
      const int mesh = model.nodes[i].mesh;
      if (mesh >= 0 && mesh < static_cast<int>(model.meshes.size())) {
        mesh_index = mesh;
        node_index = i;
        break;
      }
    }
    if (mesh_index < 0) mesh_index = 0;  // a mesh no node uses: untransformed
  }

  Geometry g = LoadGeometry(model, mesh_index, name,
                            static_cast<std::size_t>(options.max_sequence_coordinates));
  const int raw_vertices = g.num_vertices;
  const int distinct_positions = CountDistinctPositions(g.base);
  if (options.gltf_weld_vertices) WeldVertices(&g);
  const int num_targets = static_cast<int>(g.targets.size());
  const tinygltf::Mesh& mesh = model.meshes[mesh_index];
  const std::size_t max_coordinates = static_cast<std::size_t>(options.max_sequence_coordinates);

  // Weights per frame.
  std::vector<std::vector<double>> weights;
  std::vector<std::string> frame_names;
  double rate_hz = 0.0;
  if (sampler != nullptr) {
    const std::string where = "animation " + std::to_string(options.gltf_animation) + " sampler";
    if (num_targets == 0)
      ThrowInputError(name, where, "weights channel drives a mesh without morph targets");
    const bool cubic = sampler->interpolation == "CUBICSPLINE";
    const bool step = sampler->interpolation == "STEP";
    if (!cubic && !step && sampler->interpolation != "LINEAR") {
      ThrowInputError(name, where,
                      "unknown interpolation '" + internal::Excerpt(sampler->interpolation) + "'");
    }
    const AccessorReader reader(model, name);
    std::vector<double> times =
        reader.Read(sampler->input, TINYGLTF_TYPE_SCALAR, {TINYGLTF_COMPONENT_TYPE_FLOAT}, false,
                    "keyframe times");
    if (times.empty()) ThrowInputError(name, where, "no keyframes");
    for (std::size_t k = 1; k < times.size(); ++k) {
      if (times[k] < times[k - 1]) {
        ThrowInputError(name, where,
                        "keyframe time " + std::to_string(k) + " (" + Number(times[k]) +
                            " s) is before the previous one");
      }
    }
    std::vector<double> values =
        reader.Read(sampler->output, TINYGLTF_TYPE_SCALAR,
                    {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE,
                     TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT,
                     TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                    true, "morph weights");
    const std::size_t per_key = static_cast<std::size_t>(num_targets) * (cubic ? 3 : 1);
    if (values.size() != times.size() * per_key) {
      ThrowInputError(name, where,
                      std::to_string(values.size()) + " weights for " +
                          std::to_string(times.size()) + " keyframes and " +
                          std::to_string(num_targets) + " morph targets, expected " +
                          std::to_string(times.size() * per_key));
    }
    const WeightsTrack track(times, std::move(values), num_targets, cubic, step);
    std::size_t num_frames = times.size();
    if (options.gltf_sample_rate_hz > 0) {
      const double span = times.back() - times.front();
      const double n = std::floor(span * options.gltf_sample_rate_hz + 1e-6) + 1;
      if (!(n <= static_cast<double>(max_coordinates))) {
        ThrowInputError(
            name, where,
            "animation too long to sample at " + Number(options.gltf_sample_rate_hz) + " Hz");
      }
      num_frames = static_cast<std::size_t>(n);
    }
    if (num_frames > max_coordinates / (3 * static_cast<std::size_t>(g.num_vertices))) {
      ThrowInputError(name, where,
                      std::to_string(num_frames) + " frames of " + std::to_string(g.num_vertices) +
                          " vertices: too large");
    }
    weights.assign(num_frames, std::vector<double>(num_targets));
    for (std::size_t f = 0; f < num_frames; ++f) {
      if (options.gltf_sample_rate_hz > 0) {
        track.At(times.front() + static_cast<double>(f) / options.gltf_sample_rate_hz,
                 weights[f].data());
      } else {
        track.AtKey(f, weights[f].data());
      }
    }
    rate_hz = options.gltf_sample_rate_hz > 0 ? options.gltf_sample_rate_hz : UniformRate(times);
    animation_text += ": " + std::to_string(times.size()) + " keyframes " + Number(times.front()) +
                      ".." + Number(times.back()) + " s, " + sampler->interpolation +
                      (options.gltf_sample_rate_hz > 0
                           ? ", resampled at " + Number(options.gltf_sample_rate_hz) + " Hz"
                           : ", one frame per keyframe");
  } else if (num_targets > 0) {
    // No animation: one frame per morph target at full weight.
    if (static_cast<std::size_t>(num_targets) >
        max_coordinates / (3 * static_cast<std::size_t>(g.num_vertices))) {
      ThrowInputError(name, "mesh " + std::to_string(mesh_index),
                      "too many morph targets x vertices");
    }
    for (int t = 0; t < num_targets; ++t) {
      weights.emplace_back(num_targets, 0.0);
      weights.back()[t] = 1.0;
    }
    const tinygltf::Value& names = mesh.extras.Get("targetNames");
    for (int t = 0; t < num_targets; ++t) {
      std::string target_name = "target_" + std::to_string(t);
      if (names.IsArray() && static_cast<int>(names.ArrayLen()) == num_targets &&
          names.Get(t).IsString()) {
        target_name = names.Get(t).Get<std::string>();
      }
      frame_names.push_back(target_name);
    }
    if (animation_text.empty()) animation_text = "no animation: one frame per morph target";
  } else {
    weights.emplace_back();  // the base mesh alone
    if (animation_text.empty()) animation_text = "no animation and no morph targets: the base mesh";
  }

  // Frames = base + sum_i w_i * target_i, in the node's world frame.
  const Eigen::Map<const Eigen::Matrix3Xd> base(g.base.data(), 3, g.num_vertices);
  MeshSequence sequence;
  sequence.topology = std::move(g.topology);
  sequence.frames.reserve(weights.size());
  for (const std::vector<double>& w : weights) {
    Eigen::Matrix3Xd frame = base;
    for (int t = 0; t < num_targets; ++t) {
      if (w[t] != 0.0) {
        frame += w[t] * Eigen::Map<const Eigen::Matrix3Xd>(g.targets[t].data(), 3, g.num_vertices);
      }
    }
    sequence.frames.push_back(std::move(frame));
  }
  sequence.rest = Eigen::Matrix3Xd(base);
  if (node_index >= 0) {
    const Eigen::Affine3d world = NodeWorldTransform(model, node_index, name);
    if (!world.matrix().isIdentity(0.0)) {
      for (Eigen::Matrix3Xd& frame : sequence.frames) frame = world * frame;
      *sequence.rest = world * *sequence.rest;
    }
  }
  sequence.frame_names = std::move(frame_names);
  sequence.rate_hz = rate_hz;
  sequence.description =
      "glTF mesh " + std::to_string(mesh_index) + " '" + internal::Excerpt(mesh.name) + "'" +
      (node_index >= 0 ? " (node " + std::to_string(node_index) + ")" : "") + ": " +
      std::to_string(raw_vertices) + " vertices (" + std::to_string(distinct_positions) +
      " distinct positions" +
      (options.gltf_weld_vertices ? ", welded to " + std::to_string(sequence.num_vertices()) : "") +
      "), " + std::to_string(sequence.topology.num_faces()) + " triangles, " +
      std::to_string(num_targets) + " morph targets" +
      (g.skipped_primitives > 0
           ? ", " + std::to_string(g.skipped_primitives) + " point/line primitives (no faces)"
           : "") +
      "; " + animation_text;
  ValidateMeshSequence(sequence, name);
  return sequence;
}

// ------------------------------------------------------------------------------------------
// Writer

namespace {

std::string Base64(const std::string& bytes) {
  static const char kTable[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v = (static_cast<std::uint8_t>(bytes[i]) << 16) |
                            (static_cast<std::uint8_t>(bytes[i + 1]) << 8) |
                            static_cast<std::uint8_t>(bytes[i + 2]);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += kTable[v & 63];
  }
  if (i < bytes.size()) {
    std::uint32_t v = static_cast<std::uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 1]) << 8;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += (i + 1 < bytes.size()) ? kTable[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

void AppendU32(std::string* out, std::uint32_t u) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}
void AppendF32(std::string* out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  AppendU32(out, u);
}

float ToFloat(double value, const std::string& where) {
  if (!(std::abs(value) <= std::numeric_limits<float>::max())) {
    ThrowInputError("glTF output", where, "coordinate " + Number(value) + " exceeds float32 range");
  }
  return static_cast<float>(value);
}

class GltfBuilder {
 public:
  // Appends a buffer view holding `bytes` (4-byte aligned) and returns its index.
  int AddView(const std::string& bytes, int target) {
    while (buffer_.size() % 4 != 0) buffer_.push_back('\0');
    nlohmann::json view = nlohmann::json::object();
    view["buffer"] = 0;
    view["byteOffset"] = buffer_.size();
    view["byteLength"] = bytes.size();
    if (target != 0) view["target"] = target;
    buffer_ += bytes;
    views_.push_back(std::move(view));
    return static_cast<int>(views_.size()) - 1;
  }

  // A float accessor over floats (count x components) with min and max.
  int AddFloatAccessor(const std::vector<float>& values, int components, const char* type,
                       int target) {
    std::string bytes;
    bytes.reserve(values.size() * 4);
    for (float v : values) AppendF32(&bytes, v);
    const int view = AddView(bytes, target);
    const std::size_t count = values.size() / components;
    std::vector<float> lo(components, std::numeric_limits<float>::max());
    std::vector<float> hi(components, std::numeric_limits<float>::lowest());
    for (std::size_t i = 0; i < count; ++i) {
      for (int c = 0; c < components; ++c) {
        lo[c] = std::min(lo[c], values[i * components + c]);
        hi[c] = std::max(hi[c], values[i * components + c]);
      }
    }
    nlohmann::json accessor = nlohmann::json::object();
    accessor["bufferView"] = view;
    accessor["componentType"] = TINYGLTF_COMPONENT_TYPE_FLOAT;
    accessor["count"] = count;
    accessor["type"] = type;
    if (count > 0) {
      accessor["min"] = std::vector<double>(lo.begin(), lo.end());
      accessor["max"] = std::vector<double>(hi.begin(), hi.end());
    }
    accessors_.push_back(std::move(accessor));
    return static_cast<int>(accessors_.size()) - 1;
  }

  int AddIndexAccessor(const Eigen::Matrix3Xi& triangles) {
    std::string bytes;
    bytes.reserve(triangles.size() * 4);
    for (Eigen::Index t = 0; t < triangles.cols(); ++t) {
      for (int c = 0; c < 3; ++c) AppendU32(&bytes, static_cast<std::uint32_t>(triangles(c, t)));
    }
    const int view = AddView(bytes, 34963);  // ELEMENT_ARRAY_BUFFER
    nlohmann::json accessor = nlohmann::json::object();
    accessor["bufferView"] = view;
    accessor["componentType"] = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    accessor["count"] = triangles.size();
    accessor["type"] = "SCALAR";
    accessors_.push_back(std::move(accessor));
    return static_cast<int>(accessors_.size()) - 1;
  }

  std::string& buffer() { return buffer_; }
  nlohmann::json& views() { return views_; }
  nlohmann::json& accessors() { return accessors_; }

 private:
  std::string buffer_;
  nlohmann::json views_ = nlohmann::json::array();
  nlohmann::json accessors_ = nlohmann::json::array();
};

}  // namespace

std::string FormatGltf(const MeshSequence& sequence, bool binary, double default_rate_hz) {
  const int n = sequence.num_vertices();
  const int num_frames = sequence.num_frames();
  const Eigen::Matrix3Xd& base = sequence.RestOrFirstFrame();
  GltfBuilder builder;

  std::vector<float> base_f(3 * static_cast<std::size_t>(n));
  for (int v = 0; v < n; ++v) {
    for (int c = 0; c < 3; ++c) base_f[3 * v + c] = ToFloat(base(c, v), "base mesh");
  }
  const int position_accessor = builder.AddFloatAccessor(base_f, 3, "VEC3", 34962);  // ARRAY_BUFFER
  const Eigen::Matrix3Xi triangles = sequence.topology.Triangles();
  const int index_accessor = triangles.cols() > 0 ? builder.AddIndexAccessor(triangles) : -1;

  nlohmann::json targets = nlohmann::json::array();
  nlohmann::json target_names = nlohmann::json::array();
  std::vector<float> delta(3 * static_cast<std::size_t>(n));
  for (int f = 0; f < num_frames; ++f) {
    const Eigen::Matrix3Xd& frame = sequence.frames[f];
    for (int v = 0; v < n; ++v) {
      for (int c = 0; c < 3; ++c) {
        // Displacement from the float32 base, so that base + target reproduces the frame to
        // float precision of the displacement.
        delta[3 * v + c] =
            ToFloat(frame(c, v) - static_cast<double>(base_f[3 * v + c]), AtFrame(f + 1));
      }
    }
    nlohmann::json target = nlohmann::json::object();
    target["POSITION"] = builder.AddFloatAccessor(delta, 3, "VEC3", 34962);
    targets.push_back(std::move(target));
    if (!sequence.frame_names.empty()) {
      target_names.push_back(sequence.frame_names[f]);
    } else {
      std::string number = std::to_string(f + 1);
      number.insert(0, number.size() < 6 ? 6 - number.size() : 0, '0');
      target_names.push_back("frame_" + number);
    }
  }

  const double rate = sequence.rate_hz > 0 ? sequence.rate_hz : default_rate_hz;
  std::vector<float> times(num_frames);
  for (int f = 0; f < num_frames; ++f) times[f] = static_cast<float>(f / rate);
  const int time_accessor = builder.AddFloatAccessor(times, 1, "SCALAR", 0);
  std::vector<float> weights(static_cast<std::size_t>(num_frames) * num_frames, 0.0f);
  for (int f = 0; f < num_frames; ++f) weights[static_cast<std::size_t>(f) * num_frames + f] = 1.0f;
  const int weight_accessor = builder.AddFloatAccessor(weights, 1, "SCALAR", 0);

  using Json = nlohmann::json;
  Json primitive = Json::object();
  primitive["attributes"] = Json::object({{"POSITION", position_accessor}});
  primitive["mode"] = triangles.cols() > 0 ? TINYGLTF_MODE_TRIANGLES : TINYGLTF_MODE_POINTS;
  primitive["targets"] = targets;
  if (index_accessor >= 0) primitive["indices"] = index_accessor;

  while (builder.buffer().size() % 4 != 0) builder.buffer().push_back('\0');
  Json buffer = Json::object();
  buffer["byteLength"] = builder.buffer().size();
  if (!binary) {
    buffer["uri"] = "data:application/octet-stream;base64," + Base64(builder.buffer());
  }
  Json mesh = Json::object();
  mesh["name"] = "mesh_sequence";
  mesh["primitives"] = Json::array();
  mesh["primitives"].push_back(primitive);
  mesh["weights"] = std::vector<double>(num_frames, 0.0);
  mesh["extras"] = Json::object();
  mesh["extras"]["targetNames"] = target_names;

  Json node = Json::object();
  node["mesh"] = 0;
  node["name"] = "mesh_sequence";
  Json scene = Json::object();
  scene["nodes"] = std::vector<int>{0};

  Json sampler = Json::object();
  sampler["input"] = time_accessor;
  sampler["output"] = weight_accessor;
  sampler["interpolation"] = "LINEAR";
  Json channel = Json::object();
  channel["sampler"] = 0;
  channel["target"] = Json::object();
  channel["target"]["node"] = 0;
  channel["target"]["path"] = "weights";
  Json animation = Json::object();
  animation["name"] = "frames";
  animation["samplers"] = Json::array();
  animation["samplers"].push_back(sampler);
  animation["channels"] = Json::array();
  animation["channels"].push_back(channel);

  Json root = Json::object();
  root["asset"] = Json::object();
  root["asset"]["version"] = "2.0";
  root["asset"]["generator"] = "meshsteer";
  root["scene"] = 0;
  root["scenes"] = Json::array();
  root["scenes"].push_back(scene);
  root["nodes"] = Json::array();
  root["nodes"].push_back(node);
  root["meshes"] = Json::array();
  root["meshes"].push_back(mesh);
  root["accessors"] = builder.accessors();
  root["bufferViews"] = builder.views();
  root["buffers"] = Json::array();
  root["buffers"].push_back(buffer);
  root["animations"] = Json::array();
  root["animations"].push_back(animation);
  std::string json = root.dump();
  if (!binary) return json;

  while (json.size() % 4 != 0) json.push_back(' ');
  std::string out;
  const std::size_t total = 12 + 8 + json.size() + 8 + builder.buffer().size();
  if (total > std::numeric_limits<std::uint32_t>::max()) {
    ThrowInputError("glTF output", "", "sequence too large for a GLB file (4 GiB)");
  }
  out.reserve(total);
  out += "glTF";
  AppendU32(&out, 2);
  AppendU32(&out, static_cast<std::uint32_t>(total));
  AppendU32(&out, static_cast<std::uint32_t>(json.size()));
  AppendU32(&out, 0x4E4F534Au);  // "JSON"
  out += json;
  AppendU32(&out, static_cast<std::uint32_t>(builder.buffer().size()));
  AppendU32(&out, 0x004E4942u);  // "BIN\0"
  out += builder.buffer();
  return out;
}

}  // namespace meshsteer
