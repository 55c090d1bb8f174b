#include "transfer/marker_spec.h"

#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "core/error.h"

namespace meshsteer {

int MarkerSpec::Find(const std::string& name) const {
  for (int i = 0; i < num_markers(); ++i)
    if (names[i] == name) return i;
  return -1;
}

namespace {

std::string Where(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  if (mark.line < 0) return "";
  return AtLine(static_cast<std::uint64_t>(mark.line) + 1);
}

int MarkerIndexOrThrow(const MarkerSpec& spec, const YAML::Node& node, const std::string& source,
                       const std::string& what) {
  if (!node.IsScalar()) ThrowInputError(source, Where(node), what + ": expected a marker name");
  const std::string name = node.as<std::string>();
  const int index = spec.Find(name);
  if (index < 0)
    ThrowInputError(source, Where(node),
                    what + " names marker '" + name + "', which is not in 'markers'");
  return index;
}

void CheckStructure(const MarkerSpec& spec, const std::string& source) {
  if (spec.names.empty()) ThrowInputError(source, "", "the spec lists no markers");
  if (spec.vertices.size() != spec.names.size())
    ThrowInputError(source, "", "one vertex per marker expected");
  std::set<std::string> seen;
  for (int i = 0; i < spec.num_markers(); ++i) {
    if (spec.names[i].empty()) ThrowInputError(source, "", "empty marker name");
    if (!seen.insert(spec.names[i]).second)
      ThrowInputError(source, "marker '" + spec.names[i] + "'", "marker name repeated");
    if (spec.vertices[i] < 0)
      ThrowInputError(source, "marker '" + spec.names[i] + "'",
                      "vertex must be >= 0, found " + std::to_string(spec.vertices[i]));
  }
  const int m = spec.num_markers();
  if (spec.reference) {
    const auto [a, b] = *spec.reference;
    if (a < 0 || a >= m || b < 0 || b >= m)
      ThrowInputError(source, "reference", "marker index out of range");
    if (a == b) ThrowInputError(source, "reference", "the reference edge needs two distinct markers");
  }
  for (size_t l = 0; l < spec.limbs.size(); ++l) {
    const auto& limb = spec.limbs[l];
    const std::string where = "limb " + std::to_string(l + 1);
    if (limb.size() < 2)
      ThrowInputError(source, where, "a limb is a path of at least 2 markers, found " +
                                         std::to_string(limb.size()));
    std::set<int> used;
    for (int k : limb) {
      if (k < 0 || k >= m) ThrowInputError(source, where, "marker index out of range");
      if (!used.insert(k).second)
        ThrowInputError(source, where,
                        "not a simple path: marker '" + spec.names[k] + "' appears twice");
    }
  }
}

}  // namespace

MarkerSpec ParseMarkerSpec(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    ThrowInputError(source, e.mark.line >= 0 ? AtLine(e.mark.line + 1) : "",
                    "YAML syntax error: " + e.msg);
  }
  if (!root.IsMap()) ThrowInputError(source, "", "expected a YAML map with a 'markers' entry");
  MarkerSpec spec;
  try {
    const YAML::Node markers = root["markers"];
    if (!markers || !markers.IsMap() || markers.size() == 0)
      ThrowInputError(source, "", "'markers' must be a non-empty map name -> vertex (0-based)");
    for (const auto& entry : markers) {
      const std::string name = entry.first.as<std::string>();
      if (!entry.second.IsScalar())
        ThrowInputError(source, Where(entry.second), "marker '" + name + "': expected a vertex index");
      long long vertex = 0;
      try {
        vertex = entry.second.as<long long>();
      } catch (const YAML::Exception&) {
        ThrowInputError(source, Where(entry.second),
                        "marker '" + name + "': vertex must be an integer, found '" +
                            entry.second.as<std::string>() + "'");
      }
      if (vertex < 0 || vertex > 2000000000LL)
        ThrowInputError(source, Where(entry.second),
                        "marker '" + name + "': vertex must be >= 0 (0-based), found " +
                            std::to_string(vertex));
      if (spec.Find(name) >= 0)
        ThrowInputError(source, Where(entry.first), "marker '" + name + "' listed twice");
      spec.names.push_back(name);
      spec.vertices.push_back(static_cast<int>(vertex));
    }
    for (const auto& entry : root) {
      const std::string key = entry.first.as<std::string>();
      if (key != "markers" && key != "reference" && key != "limbs")
        ThrowInputError(source, Where(entry.first),
                        "unknown key '" + key + "' (expected markers, reference, limbs)");
    }
    if (const YAML::Node ref = root["reference"]) {
      if (!ref.IsSequence() || ref.size() != 2)
        ThrowInputError(source, Where(ref), "'reference' must be a list of two marker names");
      const int a = MarkerIndexOrThrow(spec, ref[0], source, "reference");
      const int b = MarkerIndexOrThrow(spec, ref[1], source, "reference");
      if (a == b)
        ThrowInputError(source, Where(ref), "the reference edge needs two distinct markers");
      spec.reference = std::make_pair(a, b);
    }
    if (const YAML::Node limbs = root["limbs"]) {
      if (!limbs.IsSequence()) ThrowInputError(source, Where(limbs), "'limbs' must be a list of paths");
      for (size_t l = 0; l < limbs.size(); ++l) {
        const YAML::Node path = limbs[l];
        const std::string what = "limb " + std::to_string(l + 1);
        if (!path.IsSequence())
          ThrowInputError(source, Where(path), what + " must be a list of marker names");
        std::vector<int> limb;
        for (size_t k = 0; k < path.size(); ++k)
          limb.push_back(MarkerIndexOrThrow(spec, path[k], source, what));
        spec.limbs.push_back(std::move(limb));
      }
    }
  } catch (const YAML::Exception& e) {
    ThrowInputError(source, e.mark.line >= 0 ? AtLine(e.mark.line + 1) : "", e.msg);
  }
  CheckStructure(spec, source);
  return spec;
}

MarkerSpec ReadMarkerSpec(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError(path, "", "cannot open the marker spec file");
  std::ostringstream text;
  text << in.rdbuf();
  return ParseMarkerSpec(text.str(), path);
}

std::string FormatMarkerSpec(const MarkerSpec& spec) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "markers" << YAML::Value << YAML::BeginMap;
  for (int i = 0; i < spec.num_markers(); ++i)
    out << YAML::Key << spec.names[i] << YAML::Value << spec.vertices[i];
  out << YAML::EndMap;
  if (spec.reference) {
    out << YAML::Key << "reference" << YAML::Value << YAML::Flow << YAML::BeginSeq
        << spec.names[spec.reference->first] << spec.names[spec.reference->second]
        << YAML::EndSeq;
  }
  if (!spec.limbs.empty()) {
    out << YAML::Key << "limbs" << YAML::Value << YAML::BeginSeq;
    for (const auto& limb : spec.limbs) {
      out << YAML::Flow << YAML::BeginSeq;
      for (int k : limb) out << spec.names[k];
      out << YAML::EndSeq;
    }
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

void CheckMarkerSpec(const MarkerSpec& spec, int num_vertices, const std::string& source) {
  CheckStructure(spec, source);
  for (int i = 0; i < spec.num_markers(); ++i) {
    if (spec.vertices[i] >= num_vertices)
      ThrowInputError(source, "marker '" + spec.names[i] + "'",
                      "vertex " + std::to_string(spec.vertices[i]) +
                          " is out of range: the mesh has " + std::to_string(num_vertices) +
                          " vertices (0-based indices 0.." + std::to_string(num_vertices - 1) + ")");
  }
}

std::vector<int> MatchSpecMarkers(const MarkerSpec& spec, const MarkerTrajectories& markers,
                                  const std::string& markers_source) {
  std::vector<int> columns;
  std::string missing;
  for (const auto& name : spec.names) {
    const auto index = markers.FindMarker(name);
    if (!index) {
      missing += (missing.empty() ? "'" : ", '") + name + "'";
      columns.push_back(-1);
    } else {
      columns.push_back(*index);
    }
  }
  if (!missing.empty()) {
    std::string have;
    for (int k = 0; k < markers.num_markers() && k < 20; ++k)
      have += (k ? ", " : "") + markers.name(k);
    ThrowInputError(markers_source, "",
                    "the marker spec needs markers missing from this file: " + missing +
                        " (the file has: " + have + ")");
  }
  return columns;
}

}  // namespace meshsteer
