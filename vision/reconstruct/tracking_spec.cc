#include "vision/reconstruct/tracking_spec.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "core/error.h"

namespace meshsteer::reconstruct {

std::optional<int> TrackingSpec::FindTag(int tag_id) const {
  for (std::size_t k = 0; k < markers.size(); ++k)
    if (markers[k].tag_id == tag_id) return static_cast<int>(k);
  return std::nullopt;
}

namespace {

// Hue of an RGB colour in [0, 1] (HSV), or -1 for a grey.
double HueOfRgb(double r, double g, double b) {
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b});
  if (!(mx - mn > 1e-6)) return -1.0;
  double h;
  if (mx == r) h = 60.0 * std::fmod((g - b) / (mx - mn) + 6.0, 6.0);
  else if (mx == g) h = 60.0 * ((b - r) / (mx - mn) + 2.0);
  else h = 60.0 * ((r - g) / (mx - mn) + 4.0);
  return std::fmod(h + 360.0, 360.0);
}

double HueDistance(double a, double b) {
  const double d = std::fabs(a - b);
  return std::min(d, 360.0 - d);
}

}  // namespace

std::optional<double> KnownColourHue(const std::string& name) {
  // The synthetic world's palette (samples/scene/scene_world.cc), as hues of its RGB values.
  static const std::map<std::string, double> kHues = {
      {"red", HueOfRgb(0.95, 0.10, 0.10)},    {"orange", HueOfRgb(1.00, 0.55, 0.05)},
      {"yellow", HueOfRgb(0.95, 0.90, 0.10)}, {"green", HueOfRgb(0.10, 0.85, 0.15)},
      {"cyan", HueOfRgb(0.10, 0.90, 0.90)},   {"blue", HueOfRgb(0.15, 0.25, 0.95)},
      {"violet", HueOfRgb(0.55, 0.20, 0.95)}, {"magenta", HueOfRgb(0.90, 0.10, 0.90)},
      {"lime", HueOfRgb(0.55, 0.95, 0.10)}};
  const auto it = kHues.find(name);
  if (it == kHues.end()) return std::nullopt;
  return it->second;
}

int TrackingSpec::num_colours() const {
  int n = 0;
  for (const TrackedMarker& m : markers) n = std::max(n, m.colour_id + 1);
  return n;
}

double TrackingSpec::ColourHue(int colour_id) const {
  for (const TrackedMarker& m : markers)
    if (m.colour_id == colour_id) return m.hue_deg;
  return -1.0;
}

std::string TrackingSpec::ColourName(int colour_id) const {
  for (const TrackedMarker& m : markers)
    if (m.colour_id == colour_id) return m.colour;
  return "";
}

double TrackingSpec::ColourTolerance(int colour_id) const {
  const double hue = ColourHue(colour_id);
  // At most 12 degrees: wider windows take in the synthetic horse's brown skin (~30 deg).
  double gap = 24.0;
  for (int c = 0; c < num_colours(); ++c)
    if (c != colour_id) gap = std::min(gap, HueDistance(hue, ColourHue(c)));
  return 0.5 * gap;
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
    if (spec.kind != "apriltag" && spec.kind != "sphere")
      ThrowInputError(path, "tracking.kind",
                      "expected kind apriltag or sphere, found '" + spec.kind + "'");
    if (tracking["tag_family"]) spec.tag_family = tracking["tag_family"].as<std::string>();
    if (tracking["sphere_radius_m"]) {
      spec.sphere_radius_m = tracking["sphere_radius_m"].as<double>();
      if (!(spec.sphere_radius_m > 0 && spec.sphere_radius_m < 10))
        ThrowInputError(path, "tracking.sphere_radius_m",
                        "expected a radius in metres (> 0 and < 10), found " +
                            tracking["sphere_radius_m"].as<std::string>());
    }
    const YAML::Node list = tracking["list"];
    if (!list || !list.IsSequence() || list.size() == 0)
      ThrowInputError(path, "tracking.list", "expected a non-empty list of markers");
    std::set<std::string> names;
    std::set<int> ids;
    std::map<std::string, int> colour_ids;
    for (std::size_t k = 0; k < list.size(); ++k) {
      const YAML::Node e = list[k];
      const std::string where = "tracking.list entry " + std::to_string(k + 1) + " (line " +
                                std::to_string(e.Mark().line + 1) + ")";
      TrackedMarker m;
      if (spec.spheres()) {
        if (!e.IsMap() || !e["name"] || !e["colour"])
          ThrowInputError(path, where, "expected {name: NAME, colour: COLOUR[, colour_rgb: [R, G, B]]}");
        m.colour = e["colour"].as<std::string>();
        if (e["colour_rgb"]) {
          const YAML::Node rgb = e["colour_rgb"];
          if (!rgb.IsSequence() || rgb.size() != 3)
            ThrowInputError(path, where, "colour_rgb: expected [R, G, B] in 0..1");
          m.hue_deg = HueOfRgb(rgb[0].as<double>(), rgb[1].as<double>(), rgb[2].as<double>());
          if (m.hue_deg < 0)
            ThrowInputError(path, where, "colour_rgb is a grey: colour markers need a hue");
        } else if (const std::optional<double> h = KnownColourHue(m.colour)) {
          m.hue_deg = *h;
        } else {
          ThrowInputError(path, where,
                          "unknown colour '" + m.colour +
                              "': use red, orange, yellow, lime, green, cyan, blue, violet or "
                              "magenta, or give colour_rgb: [R, G, B]");
        }
        const auto found = colour_ids.find(m.colour);
        m.colour_id = found != colour_ids.end() ? found->second : static_cast<int>(colour_ids.size());
        colour_ids.emplace(m.colour, m.colour_id);
      } else {
        if (!e.IsMap() || !e["name"] || !e["tag_id"])
          ThrowInputError(path, where, "expected {name: NAME, tag_id: ID}");
        m.tag_id = e["tag_id"].as<int>();
        if (m.tag_id < 0) ThrowInputError(path, where, "tag_id must be >= 0");
        if (!ids.insert(m.tag_id).second)
          ThrowInputError(path, where, "tag_id " + std::to_string(m.tag_id) + " appears twice");
      }
      m.name = e["name"].as<std::string>();
      if (e["vertex"]) m.vertex = e["vertex"].as<int>();
      if (m.name.empty()) ThrowInputError(path, where, "empty marker name");
      if (!names.insert(m.name).second)
        ThrowInputError(path, where, "marker name '" + m.name + "' appears twice");
      spec.markers.push_back(m);
    }
  } catch (const YAML::Exception& e) {
    ThrowInputError(path, AtLine(static_cast<std::uint64_t>(e.mark.line) + 1),
                    "malformed tracking section: " + e.msg);
  }
  return spec;
}

}  // namespace meshsteer::reconstruct
