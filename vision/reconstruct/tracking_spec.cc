#include "vision/reconstruct/tracking_spec.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <set>

#include "core/error.h"

namespace meshsteer::reconstruct {

std::optional<int> TrackingSpec::FindTag(int tag_id) const {
  for (std::size_t k = 0; k < markers.size(); ++k)
    if (markers[k].tag_id == tag_id) return static_cast<int>(k);
  return std::nullopt;
}

TrackingSpec ReadTrackingSpec(const std::string& path) {
  if (!std::filesystem::is_regular_file(path))
    ThrowInputError(path, "", "marker spec file not found");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    ThrowInputError(path, AtLine(static_cast<std::uint64_t>(e.mark.line) + 1),
                    "not valid YAML: " + e.msg);
  }
  const YAML::Node tracking = root.IsMap() ? root["tracking"] : YAML::Node();
  if (!tracking || !tracking.IsMap())
    ThrowInputError(path, "",
                    "expected a `tracking:` section with a `list:` of markers "
                    "(name, tag_id), as in the markers.yaml of `meshsteer synth`");
  TrackingSpec spec;
  try {
    if (tracking["kind"]) spec.kind = tracking["kind"].as<std::string>();
    if (spec.kind != "apriltag")
      ThrowInputError(path, "tracking.kind",
                      "only AprilTag markers are tracked so far, found kind '" + spec.kind + "'");
    if (tracking["tag_family"]) spec.tag_family = tracking["tag_family"].as<std::string>();
    const YAML::Node list = tracking["list"];
    if (!list || !list.IsSequence() || list.size() == 0)
      ThrowInputError(path, "tracking.list", "expected a non-empty list of markers");
    std::set<std::string> names;
    std::set<int> ids;
    for (std::size_t k = 0; k < list.size(); ++k) {
      const YAML::Node e = list[k];
      const std::string where = "tracking.list entry " + std::to_string(k + 1) + " (line " +
                                std::to_string(e.Mark().line + 1) + ")";
      if (!e.IsMap() || !e["name"] || !e["tag_id"])
        ThrowInputError(path, where, "expected {name: NAME, tag_id: ID}");
      TrackedMarker m;
      m.name = e["name"].as<std::string>();
      m.tag_id = e["tag_id"].as<int>();
      if (e["vertex"]) m.vertex = e["vertex"].as<int>();
      if (m.name.empty()) ThrowInputError(path, where, "empty marker name");
      if (m.tag_id < 0) ThrowInputError(path, where, "tag_id must be >= 0");
      if (!names.insert(m.name).second)
        ThrowInputError(path, where, "marker name '" + m.name + "' appears twice");
      if (!ids.insert(m.tag_id).second)
        ThrowInputError(path, where, "tag_id " + std::to_string(m.tag_id) + " appears twice");
      spec.markers.push_back(m);
    }
  } catch (const YAML::Exception& e) {
    ThrowInputError(path, AtLine(static_cast<std::uint64_t>(e.mark.line) + 1),
                    "malformed tracking section: " + e.msg);
  }
  return spec;
}

}  // namespace meshsteer::reconstruct
