#include "samples/creatures/creature.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <sstream>

#include "core/error.h"
#include "samples/creatures/implicit_surface.h"
#include "samples/creatures/mesh_checks.h"
#include "samples/creatures/surface_mesher.h"

namespace meshsteer::creatures {
namespace {

using Eigen::Vector3d;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// ---------------------------------------------------------------------------------------------
// Blueprints: a template creature in template coordinates, plus how options scale it.

// Which option scales the offset of a joint from its parent.
enum class Group { kRoot, kTorso, kLimbRoot, kLeg, kArm, kNeck, kHead, kTail };

struct JointSpec {
  std::string name;
  std::string parent;  // empty for the root
  Vector3d position;
  Group group;
  Vector3d flexion_axis = Vector3d::UnitX();
};

struct PrimitiveSpec {
  std::string joint;
  ShapePrimitive::Kind kind;
  Vector3d a, b;  // round cone ends, or ellipsoid centre (a)
  double radius_a = 0.0, radius_b = 0.0;
  Vector3d radii = Vector3d::Ones();  // ellipsoid semi-axes along x, y, z
};

struct DeformerSpec {
  std::string joint;
  double bulge_m_per_rad;   // radial swelling of the proximal (parent) segment
  double crease_m_per_rad;  // inward fold on the inner side of the bend
  double width_m;           // extent of the crease along the limb
};

struct MarkerSpec {
  std::string name;
  std::string joint;
  double along_bone;  // ray origin: joint + along_bone * (bone end - joint)
  Vector3d direction;
};

struct Blueprint {
  CreatureKind kind;
  std::string name;
  double blend_radius_m;
  std::vector<JointSpec> joints;
  std::map<std::string, Vector3d> end_sites;  // leaf joint -> bone end
  std::vector<PrimitiveSpec> primitives;
  std::vector<DeformerSpec> deformers;
  std::vector<MarkerSpec> markers;
  std::vector<MarkerSpec> named_only_markers;  // not in default_marker_names
  std::vector<std::pair<std::string, std::vector<std::string>>> legs, arms;
};

// Per-group offset scale vectors and the girth factor.
struct Scales {
  double uniform = 1.0;
  double girth = 1.0;
  std::map<Group, Vector3d> offset;
};

PrimitiveSpec Cone(const std::string& joint, const Vector3d& a, double ra, const Vector3d& b,
                   double rb) {
  return {joint, ShapePrimitive::Kind::kRoundCone, a, b, ra, rb, Vector3d::Ones()};
}
PrimitiveSpec Ellipsoid(const std::string& joint, const Vector3d& c, const Vector3d& radii) {
  return {joint, ShapePrimitive::Kind::kEllipsoid, c, c, 0.0, 0.0, radii};
}

Blueprint QuadrupedBlueprint() {
  Blueprint bp;
  bp.kind = CreatureKind::kQuadruped;
  bp.name = "quadruped";
  bp.blend_radius_m = 0.02;
  auto& j = bp.joints;
  j.push_back({"pelvis", "", {0, 1.38, -0.50}, Group::kRoot});
  j.push_back({"spine", "pelvis", {0, 1.36, -0.05}, Group::kTorso});
  j.push_back({"chest", "spine", {0, 1.38, 0.40}, Group::kTorso});
  j.push_back({"neck", "chest", {0, 1.40, 0.68}, Group::kTorso});
  j.push_back({"neck2", "neck", {0, 1.66, 0.98}, Group::kNeck});
  j.push_back({"head", "neck2", {0, 1.84, 1.16}, Group::kNeck});
  j.push_back({"tail1", "pelvis", {0, 1.40, -0.86}, Group::kTorso});
  j.push_back({"tail2", "tail1", {0, 1.22, -1.02}, Group::kTail});
  j.push_back({"tail3", "tail2", {0, 0.98, -1.08}, Group::kTail});
  bp.end_sites["head"] = {0, 1.56, 1.58};
  bp.end_sites["tail3"] = {0, 0.74, -1.10};
  for (const char* side : {"l", "r"}) {
    const double s = side[0] == 'l' ? 1.0 : -1.0;
    const std::string f = std::string("f") + side, h = std::string("h") + side;
    j.push_back({f + "_upper", "chest", {s * 0.17, 1.30, 0.58}, Group::kLimbRoot});
    j.push_back({f + "_lower", f + "_upper", {s * 0.17, 0.92, 0.36}, Group::kLeg});
    j.push_back({f + "_cannon", f + "_lower", {s * 0.17, 0.50, 0.46}, Group::kLeg});
    j.push_back({f + "_hoof", f + "_cannon", {s * 0.17, 0.17, 0.47}, Group::kLeg});
    bp.end_sites[f + "_hoof"] = {s * 0.17, 0.06, 0.53};
    j.push_back({h + "_upper", "pelvis", {s * 0.18, 1.30, -0.55}, Group::kLimbRoot});
    j.push_back({h + "_lower", h + "_upper", {s * 0.19, 0.95, -0.36}, Group::kLeg});
    j.push_back({h + "_cannon", h + "_lower", {s * 0.18, 0.58, -0.66}, Group::kLeg});
    j.push_back({h + "_hoof", h + "_cannon", {s * 0.18, 0.17, -0.60}, Group::kLeg});
    bp.end_sites[h + "_hoof"] = {s * 0.18, 0.06, -0.54};
  }
  auto& p = bp.primitives;
  p.push_back(Ellipsoid("pelvis", {0, 1.30, -0.56}, {0.25, 0.26, 0.33}));
  p.push_back(Ellipsoid("spine", {0, 1.21, -0.05}, {0.28, 0.31, 0.50}));
  p.push_back(Ellipsoid("chest", {0, 1.22, 0.40}, {0.24, 0.30, 0.32}));
  p.push_back(Cone("neck", {0, 1.30, 0.62}, 0.21, {0, 1.66, 0.98}, 0.13));
  p.push_back(Cone("neck2", {0, 1.66, 0.98}, 0.13, {0, 1.84, 1.16}, 0.11));
  p.push_back(Cone("head", {0, 1.84, 1.16}, 0.12, {0, 1.56, 1.58}, 0.075));
  p.push_back(Cone("tail1", {0, 1.40, -0.86}, 0.065, {0, 1.22, -1.02}, 0.05));
  p.push_back(Cone("tail2", {0, 1.22, -1.02}, 0.05, {0, 0.98, -1.08}, 0.045));
  p.push_back(Cone("tail3", {0, 0.98, -1.08}, 0.045, {0, 0.74, -1.10}, 0.035));
  for (const char* side : {"l", "r"}) {
    const double s = side[0] == 'l' ? 1.0 : -1.0;
    const std::string f = std::string("f") + side, h = std::string("h") + side;
    p.push_back(Cone(f + "_upper", {s * 0.17, 1.30, 0.58}, 0.11, {s * 0.17, 0.92, 0.36}, 0.085));
    p.push_back(Cone(f + "_lower", {s * 0.17, 0.92, 0.36}, 0.08, {s * 0.17, 0.50, 0.46}, 0.05));
    p.push_back(Cone(f + "_cannon", {s * 0.17, 0.50, 0.46}, 0.05, {s * 0.17, 0.17, 0.47}, 0.038));
    p.push_back(Cone(f + "_hoof", {s * 0.17, 0.17, 0.47}, 0.042, {s * 0.17, 0.06, 0.53}, 0.058));
    p.push_back(Cone(h + "_upper", {s * 0.18, 1.30, -0.55}, 0.14, {s * 0.19, 0.95, -0.36}, 0.10));
    p.push_back(Cone(h + "_lower", {s * 0.19, 0.95, -0.36}, 0.095, {s * 0.18, 0.58, -0.66}, 0.055));
    p.push_back(Cone(h + "_cannon", {s * 0.18, 0.58, -0.66}, 0.05, {s * 0.18, 0.17, -0.60}, 0.038));
    p.push_back(Cone(h + "_hoof", {s * 0.18, 0.17, -0.60}, 0.042, {s * 0.18, 0.06, -0.54}, 0.058));
  }
  bp.legs = {{"fl", {"fl_upper", "fl_lower", "fl_cannon", "fl_hoof"}},
             {"fr", {"fr_upper", "fr_lower", "fr_cannon", "fr_hoof"}},
             {"hl", {"hl_upper", "hl_lower", "hl_cannon", "hl_hoof"}},
             {"hr", {"hr_upper", "hr_lower", "hr_cannon", "hr_hoof"}}};
  for (const char* leg : {"fl", "fr", "hl", "hr"}) {
    const std::string l = leg;
    bp.deformers.push_back({l + "_lower", 0.030, 0.015, 0.06});   // elbow / stifle
    bp.deformers.push_back({l + "_cannon", 0.020, 0.012, 0.05});  // knee / hock
    bp.deformers.push_back({l + "_hoof", 0.008, 0.010, 0.04});    // fetlock
    bp.markers.push_back({"hoof_" + l, l + "_hoof", 0.5, {0, 0, 1}});
  }
  bp.deformers.push_back({"neck2", 0.025, 0.020, 0.08});
  bp.deformers.push_back({"head", 0.015, 0.015, 0.07});
  bp.deformers.push_back({"chest", 0.020, 0.010, 0.10});
  bp.markers.insert(bp.markers.begin(), {{"head", "head", 0.3, {0, 1, 0.4}},
                                         {"withers", "chest", 0.0, {0, 1, 0}},
                                         {"sacrum", "pelvis", 0.0, {0, 1, 0}}});
  return bp;
}

Blueprint BipedBlueprint() {
  Blueprint bp;
  bp.kind = CreatureKind::kBiped;
  bp.name = "biped";
  bp.blend_radius_m = 0.012;
  auto& j = bp.joints;
  j.push_back({"pelvis", "", {0, 0.98, 0.0}, Group::kRoot});
  j.push_back({"spine", "pelvis", {0, 1.12, -0.01}, Group::kTorso});
  j.push_back({"chest", "spine", {0, 1.30, -0.01}, Group::kTorso});
  j.push_back({"neck", "chest", {0, 1.50, -0.01}, Group::kTorso});
  j.push_back({"head", "neck", {0, 1.60, 0.0}, Group::kHead});
  bp.end_sites["head"] = {0, 1.74, 0.01};
  auto& p = bp.primitives;
  p.push_back(Ellipsoid("pelvis", {0, 0.95, -0.01}, {0.17, 0.12, 0.11}));
  p.push_back(Ellipsoid("spine", {0, 1.13, 0.0}, {0.145, 0.14, 0.10}));
  p.push_back(Ellipsoid("chest", {0, 1.33, -0.01}, {0.17, 0.16, 0.115}));
  p.push_back(Cone("chest", {-0.14, 1.42, -0.02}, 0.06, {0.14, 1.42, -0.02}, 0.06));
  p.push_back(Cone("neck", {0, 1.45, -0.01}, 0.055, {0, 1.62, 0.0}, 0.05));
  p.push_back(Ellipsoid("head", {0, 1.655, 0.02}, {0.075, 0.10, 0.095}));
  for (const char* side : {"l", "r"}) {
    const double s = side[0] == 'l' ? 1.0 : -1.0;
    const std::string x = std::string("_") + side;
    // The elbow bends the forearm forward: axis = (forearm direction) x z.
    const Vector3d forearm_dir = Vector3d(s * 0.12, -0.24, 0.02).normalized();
    const Vector3d elbow_axis = forearm_dir.cross(Vector3d::UnitZ()).normalized();
    j.push_back({"upperarm" + x, "chest", {s * 0.17, 1.44, -0.02}, Group::kLimbRoot});
    j.push_back({"forearm" + x, "upperarm" + x, {s * 0.30, 1.18, -0.03}, Group::kArm, elbow_axis});
    j.push_back({"hand" + x, "forearm" + x, {s * 0.42, 0.94, -0.01}, Group::kArm, elbow_axis});
    bp.end_sites["hand" + x] = {s * 0.47, 0.80, 0.0};
    j.push_back({"thigh" + x, "pelvis", {s * 0.09, 0.92, 0.0}, Group::kLimbRoot});
    j.push_back({"shin" + x, "thigh" + x, {s * 0.095, 0.50, 0.025}, Group::kLeg});
    j.push_back({"foot" + x, "shin" + x, {s * 0.10, 0.085, -0.0}, Group::kLeg});
    bp.end_sites["foot" + x] = {s * 0.11, 0.03, 0.15};
    p.push_back(Cone("upperarm" + x, {s * 0.17, 1.44, -0.02}, 0.05, {s * 0.30, 1.18, -0.03}, 0.04));
    p.push_back(Cone("forearm" + x, {s * 0.30, 1.18, -0.03}, 0.04, {s * 0.42, 0.94, -0.01}, 0.03));
    p.push_back(Cone("hand" + x, {s * 0.42, 0.94, -0.01}, 0.034, {s * 0.46, 0.83, 0.0}, 0.03));
    p.push_back(Cone("thigh" + x, {s * 0.09, 0.92, 0.0}, 0.085, {s * 0.095, 0.50, 0.025}, 0.055));
    p.push_back(Cone("shin" + x, {s * 0.095, 0.50, 0.025}, 0.052, {s * 0.10, 0.085, 0.0}, 0.038));
    p.push_back(Cone("foot" + x, {s * 0.10, 0.045, -0.05}, 0.045, {s * 0.11, 0.035, 0.15}, 0.035));
    bp.legs.push_back({"leg" + x, {"thigh" + x, "shin" + x, "foot" + x}});
    bp.arms.push_back({"arm" + x, {"upperarm" + x, "forearm" + x, "hand" + x}});
    bp.deformers.push_back({"forearm" + x, 0.012, 0.008, 0.04});  // biceps, elbow crease
    bp.deformers.push_back({"shin" + x, 0.015, 0.010, 0.05});      // thigh, back of knee
    bp.deformers.push_back({"thigh" + x, 0.012, 0.010, 0.06});     // buttock, groin crease
    bp.deformers.push_back({"hand" + x, 0.006, 0.004, 0.03});      // forearm, wrist
    bp.deformers.push_back({"foot" + x, 0.008, 0.006, 0.035});     // calf, ankle
  }
  bp.deformers.push_back({"chest", 0.010, 0.012, 0.08});
  bp.deformers.push_back({"head", 0.006, 0.008, 0.04});
  bp.markers = {{"head", "head", 0.6, {0, 1, 0}},          {"sternum", "chest", 0.2, {0, 0, 1}},
                {"pelvis", "pelvis", 0.0, {0, 0, -1}},     {"shoulder_l", "upperarm_l", 0.0, {0, 1, 0}},
                {"shoulder_r", "upperarm_r", 0.0, {0, 1, 0}}, {"elbow_l", "forearm_l", 0.0, {0, 0, -1}},
                {"elbow_r", "forearm_r", 0.0, {0, 0, -1}}, {"hand_l", "hand_l", 0.5, {1, 0, 0}},
                {"hand_r", "hand_r", 0.5, {-1, 0, 0}},     {"knee_l", "shin_l", 0.0, {0, 0, 1}},
                {"knee_r", "shin_r", 0.0, {0, 0, 1}},      {"foot_l", "foot_l", 0.6, {0, 1, 0}},
                {"foot_r", "foot_r", 0.6, {0, 1, 0}}};
  // Between the shoulder blades; by name only, so the default marker set stays as it was.
  bp.named_only_markers = {{"upper_back", "chest", 0.3, {0, 0, -1}}};
  return bp;
}

// "fl_upper" -> "f_upper", "thigh_l" -> "thigh": left and right share random factors.
std::string MirrorKey(const std::string& name) {
  std::string key = name;
  if (key.size() > 2 && (key.compare(key.size() - 2, 2, "_l") == 0 ||
                         key.compare(key.size() - 2, 2, "_r") == 0)) {
    key.resize(key.size() - 2);
  }
  if (key.size() > 2 && (key[0] == 'f' || key[0] == 'h') && (key[1] == 'l' || key[1] == 'r') &&
      key[2] == '_') {
    key.erase(1, 1);
  }
  return key;
}

// ---------------------------------------------------------------------------------------------
// Building.

struct ScaledJoint {
  Vector3d position;
  Vector3d bone_end;
  double length_ratio = 1.0;  // new bone length / template bone length
  double girth = 1.0;
};

Creature Build(const Blueprint& bp, const Scales& scales, const CreatureBuildOptions& build,
               CreatureSummary* summary) {
  const Clock::time_point t_start = Clock::now();
  const int nj = static_cast<int>(bp.joints.size());
  std::map<std::string, int> index;
  for (int i = 0; i < nj; ++i) index[bp.joints[i].name] = i;
  auto joint_index = [&](const std::string& name) {
    auto it = index.find(name);
    MESHSTEER_CHECK(it != index.end()) << "blueprint names unknown joint " << name;
    return it->second;
  };

  // Seeded per-bone factors, shared by mirrored joints, drawn in sorted-key order.
  std::set<std::string> keys;
  for (const JointSpec& js : bp.joints) keys.insert(MirrorKey(js.name));
  std::mt19937 rng(build.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::map<std::string, std::pair<double, double>> factor;  // key -> (length, girth)
  const double sigma = build.individual_variation;
  for (const std::string& key : keys) {
    const double a = std::clamp(normal(rng), -3.0, 3.0);
    const double b = std::clamp(normal(rng), -3.0, 3.0);
    factor[key] = {1.0 + sigma * a, 1.0 + sigma * b};
  }

  // Template bone ends (first child or end site).
  std::vector<Vector3d> template_end(nj);
  std::vector<int> first_child(nj, -1);
  for (int i = nj - 1; i >= 1; --i) first_child[joint_index(bp.joints[i].parent)] = i;
  for (int i = 0; i < nj; ++i) {
    if (first_child[i] >= 0) {
      template_end[i] = bp.joints[first_child[i]].position;
    } else {
      auto it = bp.end_sites.find(bp.joints[i].name);
      MESHSTEER_CHECK(it != bp.end_sites.end()) << "leaf joint without end site";
      template_end[i] = it->second;
    }
  }
  // Scaled joints: offsets from the parent scaled by group and individual factors.
  std::vector<ScaledJoint> sj(nj);
  auto offset_scale = [&](int i) -> Vector3d {
    const JointSpec& js = bp.joints[i];
    return scales.offset.at(js.group) * factor.at(MirrorKey(js.name)).first;
  };
  for (int i = 0; i < nj; ++i) {
    const JointSpec& js = bp.joints[i];
    sj[i].girth = scales.girth * factor.at(MirrorKey(js.name)).second;
    if (js.parent.empty()) {
      sj[i].position = js.position;
    } else {
      const int p = joint_index(js.parent);
      sj[i].position = sj[p].position +
                       offset_scale(i).cwiseProduct(js.position - bp.joints[p].position);
    }
  }
  for (int i = 0; i < nj; ++i) {
    if (first_child[i] >= 0) {
      sj[i].bone_end = sj[first_child[i]].position;
    } else {
      sj[i].bone_end =
          sj[i].position + offset_scale(i).cwiseProduct(template_end[i] - bp.joints[i].position);
    }
    sj[i].length_ratio = (sj[i].bone_end - sj[i].position).norm() /
                         (template_end[i] - bp.joints[i].position).norm();
  }
  // Maps a template point attached to bone i: along-bone part by the length ratio (into the
  // new bone direction), perpendicular part by the girth.
  auto map_point = [&](int i, const Vector3d& x) -> Vector3d {
    const Vector3d d_old = (template_end[i] - bp.joints[i].position).normalized();
    const Vector3d d_new = (sj[i].bone_end - sj[i].position).normalized();
    const Vector3d q = x - bp.joints[i].position;
    const double along = q.dot(d_old);
    return sj[i].position + sj[i].length_ratio * along * d_new +
           sj[i].girth * (q - along * d_old);
  };

  const double u = scales.uniform;
  ImplicitBody body(bp.blend_radius_m * u * scales.girth);
  std::vector<double> joint_radius_sum(nj, 0.0);
  std::vector<int> joint_radius_count(nj, 0);
  for (const PrimitiveSpec& ps : bp.primitives) {
    const int i = joint_index(ps.joint);
    if (ps.kind == ShapePrimitive::Kind::kRoundCone) {
      const double g = sj[i].girth * u;
      body.Add(ShapePrimitive::RoundCone(u * map_point(i, ps.a), u * map_point(i, ps.b),
                                         g * ps.radius_a, g * ps.radius_b, i));
      joint_radius_sum[i] += 0.5 * g * (ps.radius_a + ps.radius_b);
    } else {
      // Semi-axis most aligned with the bone follows the bone length, the others the girth.
      const Vector3d d = (template_end[i] - bp.joints[i].position).normalized();
      int along_axis = 0;
      d.cwiseAbs().maxCoeff(&along_axis);
      Vector3d radii = ps.radii * sj[i].girth * u;
      radii[along_axis] = ps.radii[along_axis] * sj[i].length_ratio * u;
      body.Add(ShapePrimitive::Ellipsoid(u * map_point(i, ps.a), radii,
                                         Eigen::Matrix3d::Identity(), i));
      joint_radius_sum[i] += radii.minCoeff();
    }
    ++joint_radius_count[i];
  }

  Creature c;
  c.kind = bp.kind;
  c.name = bp.name;
  Skeleton& sk = c.skeleton;
  sk.rest_positions_m.resize(3, nj);
  sk.bone_ends_m.resize(3, nj);
  sk.flexion_axes.resize(3, nj);
  for (int i = 0; i < nj; ++i) {
    sk.names.push_back(bp.joints[i].name);
    sk.parents.push_back(bp.joints[i].parent.empty() ? -1 : joint_index(bp.joints[i].parent));
    sk.rest_positions_m.col(i) = u * sj[i].position;
    sk.bone_ends_m.col(i) = u * sj[i].bone_end;
    sk.flexion_axes.col(i) = bp.joints[i].flexion_axis.normalized();
  }

  // Mesh.
  const Clock::time_point t_mesh = Clock::now();
  SurfaceMesherOptions mesher;
  double min_radius = std::numeric_limits<double>::infinity();
  for (const ShapePrimitive& prim : body.primitives()) {
    min_radius = std::min(min_radius, prim.kind == ShapePrimitive::Kind::kRoundCone
                                          ? std::min(prim.radius_a, prim.radius_b)
                                          : prim.radii.minCoeff());
  }
  mesher.grid_cell_m = build.grid_cell_m > 0.0 ? build.grid_cell_m : min_radius / 3.0;
  mesher.target_vertices = build.target_vertices;
  SurfaceMesherSummary mesh_summary;
  TriangleMesh mesh = MeshImplicitSurface(body, mesher, &mesh_summary);
  const double mesh_time = SecondsSince(t_mesh);

  // Stand on the ground: the lowest vertex at y = 0.
  const double min_y = mesh.vertices_m.row(1).minCoeff();
  mesh.vertices_m.row(1).array() -= min_y;
  sk.rest_positions_m.row(1).array() -= min_y;
  sk.bone_ends_m.row(1).array() -= min_y;
  sk.Check();
  c.rest_vertices_m = std::move(mesh.vertices_m);
  c.triangles = std::move(mesh.triangles);
  c.rest_normals = VertexNormals(c.rest_vertices_m, c.triangles);
  const int nv = c.num_vertices();

  // Skin weights: exp(-distance to the joint's solids / (0.5 mean radius)), smoothed over the
  // mesh, top 4, normalised.
  const Clock::time_point t_skin = Clock::now();
  std::vector<double> tau(nj, 0.01 * u);
  for (int i = 0; i < nj; ++i) {
    if (joint_radius_count[i] > 0) {
      tau[i] = std::max(0.01 * u, 0.5 * joint_radius_sum[i] / joint_radius_count[i]);
    }
  }
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(nj, nv);
  for (int v = 0; v < nv; ++v) {
    // Primitives were built in the lifted frame; undo the ground shift for distances.
    Vector3d x = c.rest_vertices_m.col(v);
    x.y() += min_y;
    Eigen::VectorXd score = Eigen::VectorXd::Constant(nj, std::numeric_limits<double>::infinity());
    for (const ShapePrimitive& prim : body.primitives()) {
      score[prim.joint] = std::min(score[prim.joint], std::max(0.0, prim.Distance(x)));
    }
    for (int i = 0; i < nj; ++i) {
      if (std::isfinite(score[i])) dense(i, v) = std::exp(-score[i] / tau[i]);
    }
    dense.col(v) /= dense.col(v).sum();
  }
  const std::vector<std::vector<int>> nbr = VertexNeighbours(nv, c.triangles);
  Eigen::MatrixXd next(nj, nv);
  for (int it = 0; it < build.weight_smoothing_iterations; ++it) {
    for (int v = 0; v < nv; ++v) {
      Eigen::VectorXd avg = Eigen::VectorXd::Zero(nj);
      for (int w : nbr[v]) avg += dense.col(w);
      next.col(v) = 0.5 * dense.col(v) + 0.5 * avg / static_cast<double>(nbr[v].size());
    }
    dense.swap(next);
  }
  c.skin.joints = Eigen::Matrix4Xi::Zero(4, nv);
  c.skin.weights = Eigen::Matrix4Xd::Zero(4, nv);
  c.part_labels.resize(nv);
  std::vector<int> order(nj);
  for (int v = 0; v < nv; ++v) {
    for (int i = 0; i < nj; ++i) order[i] = i;
    std::partial_sort(order.begin(), order.begin() + std::min(4, nj), order.end(),
                      [&](int a, int b) { return dense(a, v) > dense(b, v); });
    double total = 0.0;
    for (int k = 0; k < std::min(4, nj); ++k) total += dense(order[k], v);
    for (int k = 0; k < std::min(4, nj); ++k) {
      c.skin.joints(k, v) = order[k];
      c.skin.weights(k, v) = dense(order[k], v) / total;
    }
    c.part_labels[v] = order[0];
  }
  // Dense weights of the final (top-4) skin, for the deformers.
  auto weight_of = [&](int v, int joint) {
    for (int k = 0; k < 4; ++k) {
      if (c.skin.joints(k, v) == joint) return c.skin.weights(k, v);
    }
    return 0.0;
  };

  // Pose-dependent shape changes.
  for (const DeformerSpec& ds : bp.deformers) {
    const double bulge = ds.bulge_m_per_rad * u * build.muscle_bulge_scale;
    const double crease = ds.crease_m_per_rad * u * build.skin_crease_scale;
    if (bulge == 0.0 && crease == 0.0) continue;
    FlexDeformer fd;
    fd.joint = joint_index(ds.joint);
    const int j = fd.joint;
    const int p = sk.parents[j];
    MESHSTEER_CHECK(p >= 0) << "deformer on the root";
    const Vector3d pj = sk.rest_positions_m.col(j);
    const Vector3d pp = sk.rest_positions_m.col(p);
    const double lp = (pj - pp).norm();
    const Vector3d up = (pj - pp) / lp;
    const Vector3d uc = (Vector3d(sk.bone_ends_m.col(j)) - pj).normalized();
    const Vector3d axis = sk.flexion_axes.col(j);
    Vector3d bend = axis.cross(uc);
    const bool can_crease = bend.norm() > 1e-6;
    if (can_crease) bend.normalize();
    const double width = ds.width_m * u * sj[j].girth;
    std::vector<Vector3d> b_list, pos_list, neg_list;
    for (int v = 0; v < nv; ++v) {
      const Vector3d x = c.rest_vertices_m.col(v);
      const Vector3d n = c.rest_normals.col(v);
      Vector3d b = Vector3d::Zero(), fpos = Vector3d::Zero(), fneg = Vector3d::Zero();
      const double wp = weight_of(v, p);
      const double t = (x - pp).dot(up) / lp;
      if (wp > 0.0 && t > 0.0 && t < 1.0) {
        Vector3d radial = (x - pp) - t * lp * up;
        if (radial.norm() > 1e-9) {
          const double s = std::sin(M_PI * t);
          b = bulge * wp * s * s * radial.normalized();
        }
      }
      if (can_crease) {
        const double along = (x - pj).dot(uc);
        const double g = std::exp(-(along / width) * (along / width));
        Vector3d radial = (x - pj) - along * uc;
        if (g > 1e-4 && radial.norm() > 1e-9) {
          const double side = radial.normalized().dot(bend);
          const double in = side > 0.0 ? side * side : 0.0;
          const double out = side < 0.0 ? side * side : 0.0;
          fpos = crease * g * (-in + 0.4 * out) * n;
          fneg = crease * g * (-out + 0.4 * in) * n;
        }
      }
      if (b.norm() + fpos.norm() + fneg.norm() > 1e-7) {
        fd.vertices.push_back(v);
        b_list.push_back(b);
        pos_list.push_back(fpos);
        neg_list.push_back(fneg);
      }
    }
    const int m = static_cast<int>(fd.vertices.size());
    fd.bulge_m_per_rad.resize(3, m);
    fd.positive_m_per_rad.resize(3, m);
    fd.negative_m_per_rad.resize(3, m);
    for (int k = 0; k < m; ++k) {
      fd.bulge_m_per_rad.col(k) = b_list[k];
      fd.positive_m_per_rad.col(k) = pos_list[k];
      fd.negative_m_per_rad.col(k) = neg_list[k];
    }
    c.deformers.push_back(std::move(fd));
  }

  // Markers: the first vertex hit by a ray from a point on the bone.
  double edge_sum = 0.0;
  for (int t = 0; t < c.num_triangles(); ++t) {
    edge_sum += (c.rest_vertices_m.col(c.triangles(0, t)) - c.rest_vertices_m.col(c.triangles(1, t)))
                    .norm();
  }
  const double mean_edge = edge_sum / c.num_triangles();
  std::vector<MarkerSpec> marker_specs = bp.markers;
  marker_specs.insert(marker_specs.end(), bp.named_only_markers.begin(),
                      bp.named_only_markers.end());
  for (std::size_t k = 0; k < marker_specs.size(); ++k) {
    const MarkerSpec& ms = marker_specs[k];
    const int j = joint_index(ms.joint);
    const Vector3d origin = sk.rest_positions_m.col(j) +
                            ms.along_bone * (sk.bone_ends_m.col(j) - sk.rest_positions_m.col(j));
    const Vector3d dir = ms.direction.normalized();
    int best = -1;
    double best_along = std::numeric_limits<double>::infinity();
    for (int v = 0; v < nv; ++v) {
      const Vector3d q = c.rest_vertices_m.col(v) - origin;
      const double along = q.dot(dir);
      if (along <= 0.0 || (q - along * dir).norm() > 1.5 * mean_edge) continue;
      if (along < best_along) {
        best_along = along;
        best = v;
      }
    }
    MESHSTEER_CHECK(best >= 0) << "marker " << ms.name << " found no vertex";
    c.marker_vertices[ms.name] = best;
    if (k < bp.markers.size()) c.default_marker_names.push_back(ms.name);
  }

  for (const auto& [name, joints] : bp.legs) {
    Limb limb{name, {}};
    for (const std::string& jn : joints) limb.joints.push_back(joint_index(jn));
    c.legs.push_back(limb);
    const int foot = limb.joints.back();
    double lowest = std::numeric_limits<double>::infinity();
    for (int v = 0; v < nv; ++v) {
      if (c.part_labels[v] == foot) lowest = std::min(lowest, c.rest_vertices_m(1, v));
    }
    MESHSTEER_CHECK(std::isfinite(lowest)) << "foot part " << joints.back() << " is empty";
    c.foot_heights_m.push_back(sk.rest_positions_m(1, foot) - lowest);
  }
  for (const auto& [name, joints] : bp.arms) {
    Limb limb{name, {}};
    for (const std::string& jn : joints) limb.joints.push_back(joint_index(jn));
    c.arms.push_back(limb);
  }

  if (summary) {
    summary->num_vertices = nv;
    summary->num_triangles = c.num_triangles();
    summary->num_primitives = static_cast<int>(body.primitives().size());
    summary->target_edge_length_m = mesh_summary.target_edge_length_m;
    summary->mesher = mesh_summary;
    summary->mesh_time_s = mesh_time;
    summary->skin_time_s = SecondsSince(t_skin);
    summary->total_time_s = SecondsSince(t_start);
  }
  return c;
}

void CheckPositive(const std::string& owner, const std::string& field, double value,
                   double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream msg;
    msg << field << " must be in [" << lo << ", " << hi << "], found " << value;
    ThrowInputError(owner, "", msg.str());
  }
}

}  // namespace

int Creature::MarkerVertex(const std::string& name) const {
  auto it = marker_vertices.find(name);
  if (it == marker_vertices.end()) {
    ThrowInputError(this->name, "marker '" + name + "'", "no marker vertex of that name");
  }
  return it->second;
}

void CreatureBuildOptions::Check() const {
  const std::string o = "CreatureBuildOptions";
  if (target_vertices < 500 || target_vertices > 200000) {
    ThrowInputError(o, "", "target_vertices must be in [500, 200000], found " +
                               std::to_string(target_vertices));
  }
  if (grid_cell_m != 0.0) CheckPositive(o, "grid_cell_m", grid_cell_m, 0.002, 0.05);
  CheckPositive(o, "muscle_bulge_scale", muscle_bulge_scale, 0.0, 10.0);
  CheckPositive(o, "skin_crease_scale", skin_crease_scale, 0.0, 10.0);
  CheckPositive(o, "individual_variation", individual_variation, 0.0, 0.1);
  if (weight_smoothing_iterations < 0 || weight_smoothing_iterations > 1000) {
    ThrowInputError(o, "", "weight_smoothing_iterations must be in [0, 1000]");
  }
}

void QuadrupedOptions::Check() const {
  const std::string o = "QuadrupedOptions";
  CheckPositive(o, "withers_height_m", withers_height_m, 0.3, 3.0);
  CheckPositive(o, "body_length_scale", body_length_scale, 0.7, 1.4);
  CheckPositive(o, "leg_length_scale", leg_length_scale, 0.7, 1.4);
  CheckPositive(o, "neck_length_scale", neck_length_scale, 0.7, 1.4);
  CheckPositive(o, "tail_length_scale", tail_length_scale, 0.5, 1.5);
  CheckPositive(o, "girth_scale", girth_scale, 0.8, 1.25);
  build.Check();
}

void BipedOptions::Check() const {
  const std::string o = "BipedOptions";
  CheckPositive(o, "height_m", height_m, 0.5, 2.5);
  CheckPositive(o, "torso_length_scale", torso_length_scale, 0.8, 1.25);
  CheckPositive(o, "leg_length_scale", leg_length_scale, 0.8, 1.25);
  CheckPositive(o, "arm_length_scale", arm_length_scale, 0.8, 1.25);
  CheckPositive(o, "girth_scale", girth_scale, 0.8, 1.25);
  build.Check();
}

Creature MakeQuadruped(const QuadrupedOptions& options, CreatureSummary* summary) {
  options.Check();
  Scales scales;
  scales.uniform = options.withers_height_m / 1.52;
  scales.girth = options.girth_scale;
  const double body = options.body_length_scale;
  scales.offset[Group::kRoot] = Vector3d::Ones();
  scales.offset[Group::kTorso] = Vector3d(1.0, 1.0, body);
  scales.offset[Group::kLimbRoot] = Vector3d(options.girth_scale, 1.0, body);
  scales.offset[Group::kLeg] = Vector3d::Constant(options.leg_length_scale);
  scales.offset[Group::kNeck] = Vector3d::Constant(options.neck_length_scale);
  scales.offset[Group::kHead] = Vector3d::Ones();
  scales.offset[Group::kTail] = Vector3d::Constant(options.tail_length_scale);
  scales.offset[Group::kArm] = Vector3d::Ones();
  return Build(QuadrupedBlueprint(), scales, options.build, summary);
}

Creature MakeBiped(const BipedOptions& options, CreatureSummary* summary) {
  options.Check();
  Scales scales;
  scales.uniform = options.height_m / 1.75;
  scales.girth = options.girth_scale;
  scales.offset[Group::kRoot] = Vector3d::Ones();
  scales.offset[Group::kTorso] = Vector3d(1.0, options.torso_length_scale, 1.0);
  scales.offset[Group::kLimbRoot] = Vector3d(options.girth_scale, 1.0, 1.0);
  scales.offset[Group::kLeg] = Vector3d::Constant(options.leg_length_scale);
  scales.offset[Group::kArm] = Vector3d::Constant(options.arm_length_scale);
  scales.offset[Group::kNeck] = Vector3d::Ones();
  scales.offset[Group::kHead] = Vector3d::Ones();
  scales.offset[Group::kTail] = Vector3d::Ones();
  return Build(BipedBlueprint(), scales, options.build, summary);
}

Eigen::Matrix3Xd DeformedRestVertices(const Creature& creature, const Pose& pose) {
  Eigen::Matrix3Xd x = creature.rest_vertices_m;
  for (const FlexDeformer& fd : creature.deformers) {
    const double theta = TwistAngle(pose.local_rotations[fd.joint],
                                    creature.skeleton.flexion_axes.col(fd.joint));
    if (theta == 0.0) continue;
    const double a = std::abs(theta), pos = std::max(theta, 0.0), neg = std::max(-theta, 0.0);
    for (size_t k = 0; k < fd.vertices.size(); ++k) {
      x.col(fd.vertices[k]) += a * fd.bulge_m_per_rad.col(k) + pos * fd.positive_m_per_rad.col(k) +
                               neg * fd.negative_m_per_rad.col(k);
    }
  }
  return x;
}

Eigen::Matrix3Xd PoseVertices(const Creature& creature, const Pose& pose) {
  const Eigen::Matrix3Xd rest = DeformedRestVertices(creature, pose);
  const std::vector<Rigid3> transforms = SkinningTransforms(creature.skeleton, pose);
  std::vector<Eigen::Matrix<double, 3, 4>> m(transforms.size());
  for (size_t j = 0; j < transforms.size(); ++j) m[j] = transforms[j].ToMatrix();
  const int nv = creature.num_vertices();
  Eigen::Matrix3Xd out(3, nv);
  for (int v = 0; v < nv; ++v) {
    Eigen::Matrix<double, 3, 4> blend = creature.skin.weights(0, v) * m[creature.skin.joints(0, v)];
    for (int k = 1; k < 4; ++k) {
      const double w = creature.skin.weights(k, v);
      if (w != 0.0) blend += w * m[creature.skin.joints(k, v)];
    }
    out.col(v) = blend.leftCols<3>() * rest.col(v) + blend.col(3);
  }
  return out;
}

std::vector<std::vector<int>> PartVertices(const Creature& creature) {
  std::vector<std::vector<int>> parts(creature.skeleton.num_joints());
  for (int v = 0; v < creature.num_vertices(); ++v) parts[creature.part_labels[v]].push_back(v);
  return parts;
}

}  // namespace meshsteer::creatures
