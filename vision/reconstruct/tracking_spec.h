// What a tracker needs to know about the markers: names and identities (AprilTag ids).
//
// Read from the `tracking:` section of a scene's markers.yaml (samples/scene/scene_writer.cc):
//
//   tracking:
//     kind: apriltag            # apriltag (colour markers: not tracked yet)
//     tag_family: tag36h11      # optional
//     list:
//       - {name: head, vertex: 9129, tag_id: 0}
//       - ...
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
};

struct TrackingSpec {
  std::string kind = "apriltag";
  std::string tag_family;  // empty if the file names none
  std::vector<TrackedMarker> markers;

  // Index of the marker with this tag id, or nullopt.
  std::optional<int> FindTag(int tag_id) const;
};

// Throws InputError naming the file and the entry for a missing or malformed `tracking:`
// section, a kind other than apriltag, duplicate names or duplicate tag ids.
TrackingSpec ReadTrackingSpec(const std::string& path);

}  // namespace meshsteer::reconstruct

#endif  // MESHSTEER_VISION_RECONSTRUCT_TRACKING_SPEC_H_
