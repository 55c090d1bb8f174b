// Built-in sample data that needs no files: a small bending tube animation with markers on it.
// Used by `meshsteer demo` and by tests that need a valid mesh sequence and marker set.
#ifndef MESHSTEER_SAMPLES_BUILTIN_SAMPLE_DATA_H_
#define MESHSTEER_SAMPLES_BUILTIN_SAMPLE_DATA_H_

#include <string>
#include <vector>

#include "core/marker_trajectories.h"
#include "transfer/mesh_sequence.h"

namespace meshsteer {

struct SampleTubeOptions {
  int rings = 40;             // cross-sections along the tube
  int segments = 24;          // vertices per cross-section
  double length_m = 1.0;      // along +y
  double radius_m = 0.06;
  int num_frames = 48;
  double rate_hz = 24.0;
  double bend_amplitude_rad = 1.2;  // total bend at the peak of the cycle
  double bulge = 0.25;              // relative radius change of the middle with the bend

  std::string Check() const;  // empty if valid
};

// A closed (capped), watertight triangle tube standing on the floor that bends back and forth
// like a waving finger, once per sequence, with its middle bulging as it bends. Metres, y-up.
MeshSequence MakeSampleTube(const SampleTubeOptions& options = {});

// Markers at the given vertices of every frame (exact positions, all valid), with the
// sequence's rate.
MarkerTrajectories MarkersAtVertices(const MeshSequence& sequence,
                                     const std::vector<std::string>& names,
                                     const std::vector<int>& vertices);

// Five markers along the sample tube: base, low, middle, high, tip.
MarkerTrajectories SampleTubeMarkers(const MeshSequence& tube, const SampleTubeOptions& options = {});

}  // namespace meshsteer

#endif  // MESHSTEER_SAMPLES_BUILTIN_SAMPLE_DATA_H_
