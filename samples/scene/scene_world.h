// The pieces a scene is assembled from, for tests and tools that need to rebuild them: the
// creature, its gait, the marker options, and the board's motion. WriteScene uses exactly these.
#ifndef MESHSTEER_SAMPLES_SCENE_SCENE_WORLD_H_
#define MESHSTEER_SAMPLES_SCENE_SCENE_WORLD_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/rigid3.h"
#include "samples/creatures/creature.h"
#include "samples/creatures/gait.h"
#include "samples/creatures/markers.h"
#include "samples/render/boards.h"
#include "samples/scene/scene_options.h"

namespace meshsteer::scene {

// The creature of a creature scene (MakeQuadruped / MakeBiped from options.creature).
creatures::Creature MakeSceneCreature(const SceneOptions& options,
                                      creatures::CreatureSummary* summary = nullptr);

// The gait: the style's defaults (GaitOptions::ForStyle), then the scene's overrides;
// num_frames = frames, rate_hz = fps. InputError naming the gait.* key on bad values.
creatures::GaitOptions MakeSceneGait(const SceneOptions& options);

// World translation added to every pose so that the path's bounding box (root positions at
// the frame times, x and z) is centred on the origin. Metres, y = 0.
Eigen::Vector3d PathCentringShift(const SceneOptions& options);

// Distance from the skin vertex to the rendered marker centre along the vertex normal:
// skin_offset_m + tag_lift_m (tags) or + sphere_radius_m (spheres). Metres.
double MarkerCentreOffset(const SceneOptions& options);

// Marker options with offset_along_normal_m = MarkerCentreOffset: the trajectories are the
// rendered marker centres (markers.csv).
creatures::MarkerOptions MakeSceneMarkerOptions(const SceneOptions& options);

// Poses at the frame times (GenerateGait), shifted by PathCentringShift.
std::vector<creatures::Pose> MakeScenePoses(const creatures::Creature& creature,
                                            const SceneOptions& options);
// The pose at an arbitrary time (s), shifted like MakeScenePoses.
creatures::Pose ScenePoseAt(const creatures::Creature& creature, const SceneOptions& options,
                            double time_s);

// Sphere colours: the palette colour of marker k (R G B in [0, 1]) and its name.
Eigen::Vector3f MarkerColour(int k);
std::string MarkerColourName(int k);

// Board scenes: the board definition and its pose at time t (world_from_board, boards.h
// frame). The board centre follows centre_m + range_m * (smooth seeded motion in [-1, 1]).
render::BoardSpec MakeSceneBoardSpec(const SceneOptions& options);
Rigid3 SceneBoardPoseAt(const SceneOptions& options, double time_s);

// Deterministic seed derivation (SplitMix64 of seed and a stream label).
std::uint64_t DeriveSeed(std::uint64_t seed, const std::string& stream, std::uint64_t index = 0);

}  // namespace meshsteer::scene

#endif  // MESHSTEER_SAMPLES_SCENE_SCENE_WORLD_H_
