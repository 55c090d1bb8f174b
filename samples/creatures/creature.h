// Procedural creatures: a skeleton plus one closed, skinned triangle mesh with pose-dependent
// shape changes (muscle bulges, skin creases) on top of linear blend skinning.
//
// Conventions: metres; y up; the creature faces +z in its rest pose; +x is the creature's left;
// the lowest rest vertex is at y = 0 (standing on the ground). Triangles are counter-clockwise
// seen from outside.
//
//   Creature horse = MakeQuadruped(QuadrupedOptions());
//   std::vector<Pose> poses = GenerateGait(horse, GaitOptions::ForStyle(GaitStyle::kGallop));
//   Eigen::Matrix3Xd vertices_m = PoseVertices(horse, poses[10]);  // 3 x N, world frame
#ifndef MESHSTEER_SAMPLES_CREATURES_CREATURE_H_
#define MESHSTEER_SAMPLES_CREATURES_CREATURE_H_

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "samples/creatures/skeleton.h"
#include "samples/creatures/surface_mesher.h"

namespace meshsteer::creatures {

enum class CreatureKind { kQuadruped, kBiped };

// Linear blend skinning weights, at most 4 joints per vertex. Column v: joint indices and
// weights (non-negative, sum 1; unused slots have weight 0 and joint 0).
struct SkinWeights {
  Eigen::Matrix4Xi joints;
  Eigen::Matrix4Xd weights;
};

// Pose-dependent displacement driven by the flexion of one joint: theta = twist of the joint's
// local rotation about its flexion axis (radians). Rest-frame displacement of vertex
// vertices[i] = |theta| bulge.col(i) + max(theta, 0) positive.col(i) + max(-theta, 0)
// negative.col(i) (metres per radian), applied before skinning.
struct FlexDeformer {
  int joint = -1;
  std::vector<int> vertices;
  Eigen::Matrix3Xd bulge_m_per_rad;     // muscle of the proximal segment swelling radially
  Eigen::Matrix3Xd positive_m_per_rad;  // crease / stretch for flexion with theta > 0
  Eigen::Matrix3Xd negative_m_per_rad;  // the same for theta < 0
};

// A limb for the gait generator: joint indices from the limb root to the foot/hand joint.
// Quadruped legs: {upper, lower, cannon, hoof}; biped legs {thigh, shin, foot}; biped arms
// {upperarm, forearm, hand}.
struct Limb {
  std::string name;
  std::vector<int> joints;
};

struct Creature {
  CreatureKind kind = CreatureKind::kQuadruped;
  std::string name;
  Skeleton skeleton;
  Eigen::Matrix3Xd rest_vertices_m;  // 3 x N, model frame, metres
  Eigen::Matrix3Xi triangles;        // 3 x T
  Eigen::Matrix3Xd rest_normals;     // 3 x N, unit outward vertex normals at rest
  SkinWeights skin;
  std::vector<FlexDeformer> deformers;
  // Per vertex: the joint whose bone dominates (largest skin weight) = the body part.
  std::vector<int> part_labels;
  // Named marker vertices (name -> vertex index) and their default order.
  std::map<std::string, int> marker_vertices;
  std::vector<std::string> default_marker_names;
  // Legs in gait order (quadruped: fl, fr, hl, hr; biped: l, r) and arms (biped: l, r).
  std::vector<Limb> legs;
  std::vector<Limb> arms;
  // Per leg: rest height of the foot joint above the lowest vertex of that foot's part
  // (metres); the gait puts the foot joint this high above the ground in stance.
  std::vector<double> foot_heights_m;

  int num_vertices() const { return static_cast<int>(rest_vertices_m.cols()); }
  int num_triangles() const { return static_cast<int>(triangles.cols()); }
  // Vertex index of a named marker; throws InputError naming the marker otherwise.
  int MarkerVertex(const std::string& name) const;
};

// Build timings and mesh counts.
struct CreatureSummary {
  int num_vertices = 0;
  int num_triangles = 0;
  int num_primitives = 0;
  double target_edge_length_m = 0.0;
  SurfaceMesherSummary mesher;
  double mesh_time_s = 0.0;
  double skin_time_s = 0.0;
  double total_time_s = 0.0;
};

// Shared by both creatures: mesh resolution, pose-dependent shape changes, individuals.
struct CreatureBuildOptions {
  // About this many mesh vertices (the result is within roughly +-15 %). 5000..20000 intended.
  int target_vertices = 10000;
  // Marching-tetrahedra grid spacing (metres); must resolve the thinnest limb. 0 = automatic:
  // a third of the smallest solid radius (1.2 cm for the default horse, 1.0 cm for the biped).
  double grid_cell_m = 0.0;
  // Scale of the muscle bulges and of the skin creases (0 = plain linear blend skinning).
  double muscle_bulge_scale = 1.0;
  double skin_crease_scale = 1.0;
  // Individuals: relative standard deviation of random per-bone length and girth factors
  // (left and right sides get the same factor), clamped to +-3 sigma; 0 = the template.
  double individual_variation = 0.0;
  std::uint32_t seed = 0;
  // Rounds of smoothing of the skin weights over the mesh (wider, smoother blends).
  int weight_smoothing_iterations = 10;

  void Check() const;  // throws InputError
};

struct QuadrupedOptions {
  // Uniform size: the template (withers 1.52 m) is scaled by withers_height_m / 1.52; the
  // proportion scales below then act on top (a longer leg raises the withers).
  double withers_height_m = 1.5;
  double body_length_scale = 1.0;  // spine joints and torso
  double leg_length_scale = 1.0;
  double neck_length_scale = 1.0;
  double tail_length_scale = 1.0;
  double girth_scale = 1.0;  // all radii
  CreatureBuildOptions build;

  void Check() const;  // throws InputError with the offending field
};

struct BipedOptions {
  // Uniform size: the template (1.75 m tall) is scaled by height_m / 1.75.
  double height_m = 1.75;
  double torso_length_scale = 1.0;
  double leg_length_scale = 1.0;
  double arm_length_scale = 1.0;
  double girth_scale = 1.0;
  CreatureBuildOptions build;

  void Check() const;
};

// Horse-like quadruped. Joints: pelvis (root), spine, chest, neck, neck2, head, tail1..3, and
// per leg (fl, fr, hl, hr) <leg>_upper, <leg>_lower, <leg>_cannon, <leg>_hoof. Default
// markers: head, withers, sacrum, hoof_fl, hoof_fr, hoof_hl, hoof_hr.
Creature MakeQuadruped(const QuadrupedOptions& options, CreatureSummary* summary = nullptr);

// Human-like biped. Joints: pelvis (root), spine, chest, neck, head, upperarm/forearm/hand and
// thigh/shin/foot with suffix _l / _r. Default markers: head, sternum, pelvis (sacrum),
// shoulder_l/r, elbow_l/r, hand_l/r, knee_l/r, foot_l/r; by name also upper_back (between the
// shoulder blades).
Creature MakeBiped(const BipedOptions& options, CreatureSummary* summary = nullptr);

// Rest-frame vertices with the pose-dependent shape changes of `pose` (3 x N, metres); equal
// to rest_vertices_m for the rest pose.
Eigen::Matrix3Xd DeformedRestVertices(const Creature& creature, const Pose& pose);

// World-frame vertices of the creature in `pose`: shape changes, then linear blend skinning.
// 3 x N, metres; the rest pose returns rest_vertices_m exactly.
Eigen::Matrix3Xd PoseVertices(const Creature& creature, const Pose& pose);

// Vertex indices per body part: result[j] = vertices whose part label is joint j.
std::vector<std::vector<int>> PartVertices(const Creature& creature);

}  // namespace meshsteer::creatures

#endif  // MESHSTEER_SAMPLES_CREATURES_CREATURE_H_
