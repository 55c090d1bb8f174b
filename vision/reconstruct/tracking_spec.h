// What a tracker needs to know about the markers: names and identities (AprilTag ids or
// colours).
//
// Read from the `tracking:` section of a scene's markers.yaml (samples/scene/scene_writer.cc):
//
//   tracking:
//     kind: apriltag            # apriltag | sphere (coloured spheres)
//     tag_family: tag36h11      # optional
//     list:
//       - {name: head, vertex: 9129, tag_id: 0}
//       - ...
//
//   tracking:
//     kind: sphere
//     sphere_radius_m: 0.03     # optional: lets the tracker tell whole spheres from slivers
//     list:
//       - {name: head, vertex: 9129, colour: red}                  # a known colour name, or
//       - {name: hoof, vertex: 17, colour: teal, colour_rgb: [0.1, 0.6, 0.5]}   # any colour
//
// Known colour names: red, orange, yellow, lime, green, cyan, blue, violet, magenta (the
// synthetic world's palette, which has lime instead of orange, plus orange). Markers may share
// a colour (the tracker then needs a reference layout).
//
// Marker index k (MarkerId(k)) is entry k of the list.
#ifndef MESHSTEER_VISION_RECONSTRUCT_TRACKING_SPEC_H_
#define MESHSTEER_VISION_RECONSTRUCT_TRACKING_SPEC_H_

#include <optional>
#include <string>
#include <vector>

namespace meshsteer::reconstruct {

struct TrackedMarker {
  std::string name;
  int tag_id = -1;  // AprilTag id
  int vertex = -1;  // mesh vertex (optional, -1 if absent)
  // Sphere markers: the colour's name and hue (degrees, [0, 360)); colour_id numbers the
  // distinct colours of the spec in order of first appearance.
  std::string colour;
  double hue_deg = -1.0;
  int colour_id = -1;
};

struct TrackingSpec {
  std::string kind = "apriltag";  // "apriltag" or "sphere"
  std::string tag_family;  // empty if the file names none
  double sphere_radius_m = 0.0;  // spheres: their radius (0: not given)
  std::vector<TrackedMarker> markers;

  // Index of the marker with this tag id, or nullopt.
  std::optional<int> FindTag(int tag_id) const;
  bool spheres() const { return kind == "sphere"; }
  int num_colours() const;
  // Per colour id: the hue and a tolerance that keeps the spec's hues apart (half the smallest
  // gap to another colour, at most 12 degrees).
  double ColourHue(int colour_id) const;
  double ColourTolerance(int colour_id) const;
  std::string ColourName(int colour_id) const;
};

// The hue (degrees) of a known colour name, or nullopt.
std::optional<double> KnownColourHue(const std::string& name);

// Throws InputError naming the file and the entry for a missing or malformed `tracking:`
// section, an unknown kind, duplicate names or duplicate tag ids, sphere markers without a
// colour, or an unknown colour name without colour_rgb.
TrackingSpec ReadTrackingSpec(const std::string& path);

}  // namespace meshsteer::reconstruct

#endif  // MESHSTEER_VISION_RECONSTRUCT_TRACKING_SPEC_H_
