// Markers on a creature: named vertices, sampled over posed frames, optionally off the skin.
//
// A marker is a mesh vertex; its position in a frame is the posed vertex plus
// offset_along_normal_m times the posed unit vertex normal (markers sit on the skin). Each
// marker also has a per-frame surface frame (position, outward normal, tangent) for orienting
// marker cards (AprilTags) in a renderer; the tangent is the direction to a fixed neighbouring
// vertex, projected into the tangent plane, so it turns with the skin.
#ifndef MESHSTEER_SAMPLES_CREATURES_MARKERS_H_
#define MESHSTEER_SAMPLES_CREATURES_MARKERS_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/marker_trajectories.h"
#include "samples/creatures/creature.h"

namespace meshsteer::creatures {

struct MarkerOptions {
  // Named marker vertices of the creature (Creature::marker_vertices); empty = the creature's
  // default_marker_names.
  std::vector<std::string> names;
  // Extra markers spread by farthest-point sampling over the rest vertices (Euclidean), seeded
  // by the named markers; named "spread_00", "spread_01", ...
  int num_spread_markers = 0;
  // Distance of the marker from the skin along the vertex normal (metres, >= 0).
  double offset_along_normal_m = 0.0;
  // Frame rate written to the trajectories (use the gait's rate).
  double rate_hz = 30.0;

  void Check() const;  // throws InputError
};

struct MarkerSet {
  std::vector<std::string> names;
  std::vector<int> vertices;  // vertex index per marker
};

// The markers the options ask for; throws InputError naming an unknown marker.
MarkerSet SelectMarkers(const Creature& creature, const MarkerOptions& options);

// Marker surface frames of one mesh frame: 3 x M each, column m = marker m (world frame).
struct MarkerSurfaceFrame {
  Eigen::Matrix3Xd positions_m;  // off-surface positions (the trajectories' values)
  Eigen::Matrix3Xd normals;      // unit outward normals
  Eigen::Matrix3Xd tangents;     // unit, perpendicular to the normal
};

// Markers from posed vertex frames (each 3 x N, as PoseVertices returns). Fills `surface`
// (one entry per frame) if given.
MarkerTrajectories MarkersFromVertexFrames(const Creature& creature,
                                           const std::vector<Eigen::Matrix3Xd>& vertex_frames,
                                           const MarkerOptions& options,
                                           std::vector<MarkerSurfaceFrame>* surface = nullptr);

// Poses the creature in every pose and samples the markers.
MarkerTrajectories SampleMarkers(const Creature& creature, const std::vector<Pose>& poses,
                                 const MarkerOptions& options,
                                 std::vector<MarkerSurfaceFrame>* surface = nullptr);

}  // namespace meshsteer::creatures

#endif  // MESHSTEER_SAMPLES_CREATURES_MARKERS_H_
