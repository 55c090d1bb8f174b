// The pieces a scene is assembled from, for tests and tools that need to rebuild them: the
// creature, its gait, the marker options, and the board's motion. WriteScene uses exactly these.
#ifndef MESHSTEER_SAMPLES_SCENE_SCENE_WORLD_H_
#define MESHSTEER_SAMPLES_SCENE_SCENE_WORLD_H_

#include <Eigen/Core>
#include <cstdint>
#include <map>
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
// the frame times, x and z; with two performers the rear one's too) is centred on the origin.
// Metres, y = 0.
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

// Two-performer scenes (options.two_performers(), scene_options.h PerformersSceneOptions): the
// front performer is MakeSceneCreature / MakeScenePoses; the rear one is built and posed here.
//
// Seconds the rear performer is behind the front one on the path: follow_distance_m / speed.
double RearTimeLag(const SceneOptions& options);
// The rear performer: MakeSceneCreature with creature.seed = performers.rear_seed.
creatures::Creature MakeRearPerformer(const SceneOptions& options);
// The rear performer's gait: the front's, started RearTimeLag earlier (so it walks where the
// front one walked), with its leg phases shifted so that at every instant its legs are
// performers.phase_offset cycles behind the front's.
creatures::GaitOptions MakeRearGait(const SceneOptions& options);
// Poses of the rear performer at the frame times (shifted by PathCentringShift, as the front).
std::vector<creatures::Pose> MakeRearPoses(const creatures::Creature& rear,
                                           const SceneOptions& options);
creatures::Pose RearPoseAt(const creatures::Creature& rear, const SceneOptions& options,
                           double time_s);
// Both performers as one mesh (the scene's mesh and markers): the front's vertices first, then
// the rear's; marker vertices front_NAME and rear_NAME for every named marker of each;
// default markers the front's then the rear's defaults, prefixed. Rest vertices: the rear
// stands follow_distance_m behind the front (-z). It has no skeleton and cannot be posed:
// pose each performer and join the vertices with JoinPerformerVertices.
creatures::Creature JoinPerformers(const creatures::Creature& front,
                                   const creatures::Creature& rear, double follow_distance_m);
// [front_vertices, rear_vertices] (3 x (Nf + Nr)).
Eigen::Matrix3Xd JoinPerformerVertices(const Eigen::Matrix3Xd& front_vertices_m,
                                       const Eigen::Matrix3Xd& rear_vertices_m);

// The paper's Figure 1 with the procedural horse: which performer marker steers which of the
// horse's named markers (MakeQuadruped: head, withers, sacrum, hoof_fl ...). The front
// performer's feet -> the forelegs (left foot -> left fore hoof), its head -> the head, its
// upper back -> the withers; the rear performer's feet -> the hind legs, its lower back
// (pelvis marker, over the sacrum) -> the sacrum. 7 markers, as in the VHDC horse capture.
struct PerformerHorseMarker {
  std::string performer_marker;  // in a two-performer scene's markers.csv
  std::string horse_marker;      // Creature::marker_vertices of the quadruped
};
std::vector<PerformerHorseMarker> TwoPerformerHorseMapping();
// A marker spec (transfer/marker_spec.h YAML: markers, reference, limbs) naming the performer
// markers at the horse's vertices. `horse_marker_vertices`: horse marker name -> vertex (e.g.
// Creature::marker_vertices, or a horse scene's marker_spec.yaml); InputError if one of the
// mapped horse markers is missing. `header` (comment lines, each starting with '#') goes first.
std::string TwoPerformerHorseSpecYaml(const std::map<std::string, int>& horse_marker_vertices,
                                      const std::string& header);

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
