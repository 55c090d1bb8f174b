// What the renderer draws in one frame: meshes, markers and calibration boards, all in world
// coordinates (metres, y up; the floor is the plane y = 0).
#ifndef MESHSTEER_SAMPLES_RENDER_SCENE_H_
#define MESHSTEER_SAMPLES_RENDER_SCENE_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/rigid3.h"
#include "samples/render/boards.h"

namespace meshsteer::render {

// A triangle mesh, e.g. a posed creature. Shaded Lambert + ambient with area-weighted vertex
// normals; triangles should wind counter-clockwise seen from outside (the right-hand normal
// points out), otherwise the lit side is swapped. No back-face culling.
struct SceneMesh {
  std::string name;
  Eigen::Matrix3Xd vertices_in_world_m;  // 3 x N, column j is vertex j, metres
  Eigen::Matrix3Xi triangles;            // 3 x T, vertex indices (0-based) of triangle t
  Eigen::Vector3f albedo_rgb{0.72f, 0.58f, 0.48f};  // reflectance in [0, 1], R G B
};

enum class MarkerStyle {
  kAprilTag,  // a tag36h11 card lying on the skin (size: RenderOptions)
  kSphere,    // a coloured sphere sitting on the skin (radius: RenderOptions)
};

// A marker attached to the skin at `position_in_world_m`. Its rendered centre (the point whose
// projection is the ground truth) is lifted off the skin along the normal:
//   tag card centre   = position + normal * RenderOptions::tag_offset_m
//   sphere centre     = position + normal * (sphere_radius_m + sphere_gap_m)
struct SceneMarker {
  std::string name;
  MarkerStyle style = MarkerStyle::kSphere;
  int tag_id = 0;                            // tag36h11 id (kAprilTag), 0..586
  Eigen::Vector3d position_in_world_m = Eigen::Vector3d::Zero();  // on the skin, metres
  Eigen::Vector3d normal_in_world = Eigen::Vector3d::UnitY();     // outward normal (normalised here)
  // The tag's +x axis (its image columns); made orthogonal to the normal here. The tag's image
  // rows run along tangent x normal ("down" as seen from the front).
  Eigen::Vector3d tangent_in_world = Eigen::Vector3d::UnitX();
  Eigen::Vector3f colour_rgb{1.0f, 0.0f, 0.0f};  // sphere colour, [0, 1], R G B
};

// A calibration board placed in the world. x_in_world = world_from_board * x_in_board, with
// the board frame of boards.h.
struct SceneBoard {
  std::string name;
  BoardSpec spec;
  Rigid3 world_from_board;
};

struct Scene {
  std::vector<SceneMesh> meshes;
  std::vector<SceneMarker> markers;
  std::vector<SceneBoard> boards;
};

}  // namespace meshsteer::render

#endif  // MESHSTEER_SAMPLES_RENDER_SCENE_H_
