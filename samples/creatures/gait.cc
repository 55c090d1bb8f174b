#include "samples/creatures/gait.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"

namespace meshsteer::creatures {
namespace {

using Eigen::AngleAxisd;
using Eigen::Quaterniond;
using Eigen::Vector3d;

constexpr double kTwoPi = 2.0 * M_PI;

Quaterniond Rx(double a) { return Quaterniond(AngleAxisd(a, Vector3d::UnitX())); }
Quaterniond Ry(double a) { return Quaterniond(AngleAxisd(a, Vector3d::UnitY())); }
Quaterniond Rz(double a) { return Quaterniond(AngleAxisd(a, Vector3d::UnitZ())); }

// Signed angle from v to w about +x, using their (y, z) components.
double AngleAboutX(const Vector3d& v, const Vector3d& w) {
  return std::atan2(v.y() * w.z() - v.z() * w.y(), v.y() * w.y() + v.z() * w.z());
}
Vector3d YZ(const Vector3d& v) { return Vector3d(0.0, v.y(), v.z()); }

double SmoothStep(double u) { return u * u * (3.0 - 2.0 * u); }

void Fail(const std::string& what) { ThrowInputError("GaitOptions", "", what); }

// Ground path: heading frame (yaw, position on the ground) at time t.
struct PathPoint {
  double yaw = 0.0;
  Vector3d position = Vector3d::Zero();
};

PathPoint PathAt(const GaitOptions& o, double t) {
  PathPoint p;
  const double w = o.turn_rate_rad_per_s;
  const double v = o.speed_mps;
  if (std::abs(w) < 1e-12) {
    p.position = Vector3d(0.0, 0.0, v * t);
  } else {
    p.yaw = w * t;
    p.position = Vector3d(v / w * (1.0 - std::cos(w * t)), 0.0, v / w * std::sin(w * t));
  }
  return p;
}

Rigid3 HeadingFrame(const PathPoint& p) { return Rigid3(Ry(p.yaw), p.position); }

}  // namespace

std::string GaitStyleName(GaitStyle style) {
  switch (style) {
    case GaitStyle::kWalk: return "walk";
    case GaitStyle::kTrot: return "trot";
    case GaitStyle::kGallop: return "gallop";
    case GaitStyle::kRun: return "run";
    case GaitStyle::kCurvedWalk: return "curved walk";
  }
  return "unknown";
}

GaitOptions GaitOptions::ForStyle(GaitStyle style, CreatureKind kind) {
  GaitOptions o;
  o.style = style;
  const bool quad = kind == CreatureKind::kQuadruped;
  const bool fits = quad ? (style == GaitStyle::kWalk || style == GaitStyle::kTrot ||
                            style == GaitStyle::kGallop)
                         : (style == GaitStyle::kWalk || style == GaitStyle::kRun ||
                            style == GaitStyle::kCurvedWalk);
  if (!fits) {
    Fail("style '" + GaitStyleName(style) + "' is not a " + (quad ? "quadruped" : "biped") +
         " gait (quadruped: walk, trot, gallop; biped: walk, run, curved walk)");
  }
  if (quad) {
    switch (style) {
      case GaitStyle::kWalk:  // lateral sequence: hl, fl, hr, fr
        o.speed_mps = 1.5;
        o.stride_frequency_hz = 0.95;
        o.duty_factor = 0.62;
        o.leg_phases = {0.25, 0.75, 0.0, 0.5};
        o.swing_height_m = 0.10;
        o.body_bob_m = 0.015;
        break;
      case GaitStyle::kTrot:  // diagonal pairs fl+hr, fr+hl
        o.speed_mps = 3.5;
        o.stride_frequency_hz = 1.4;
        o.duty_factor = 0.42;
        o.leg_phases = {0.0, 0.5, 0.5, 0.0};
        o.swing_height_m = 0.16;
        o.body_bob_m = 0.03;
        break;
      default:  // transverse gallop: hl, hr, fl, fr, then a suspension phase
        o.speed_mps = 7.0;
        o.stride_frequency_hz = 2.0;
        o.duty_factor = 0.3;
        o.leg_phases = {0.45, 0.57, 0.0, 0.12};
        o.swing_height_m = 0.22;
        o.body_bob_m = 0.04;
        break;
    }
  } else {
    o.leg_phases = {0.0, 0.5};
    switch (style) {
      case GaitStyle::kRun:
        o.speed_mps = 3.0;
        o.stride_frequency_hz = 1.4;
        o.duty_factor = 0.35;
        o.swing_height_m = 0.20;
        o.body_bob_m = 0.03;
        break;
      default:  // walk and curved walk
        o.speed_mps = 1.2;
        o.stride_frequency_hz = 0.95;
        o.duty_factor = 0.6;
        o.swing_height_m = 0.08;
        o.body_bob_m = 0.015;
        if (style == GaitStyle::kCurvedWalk) o.turn_rate_rad_per_s = 0.35;
        break;
    }
  }
  return o;
}

void GaitOptions::Check() const {
  std::ostringstream msg;
  auto bad = [&](const std::string& field, double value, const std::string& expected) {
    std::ostringstream m;
    m << field << " must be " << expected << ", found " << value;
    Fail(m.str());
  };
  if (num_frames < 1) bad("num_frames", num_frames, ">= 1");
  if (!(rate_hz > 0.0 && std::isfinite(rate_hz))) bad("rate_hz", rate_hz, "> 0");
  if (!std::isfinite(start_time_s)) bad("start_time_s", start_time_s, "finite");
  if (!(speed_mps >= 0.0 && speed_mps <= 30.0)) bad("speed_mps", speed_mps, "in [0, 30]");
  if (!(stride_frequency_hz > 0.0 && stride_frequency_hz <= 10.0)) {
    bad("stride_frequency_hz", stride_frequency_hz, "in (0, 10]");
  }
  if (!(duty_factor > 0.05 && duty_factor < 0.95)) bad("duty_factor", duty_factor, "in (0.05, 0.95)");
  if (leg_phases.empty()) Fail("leg_phases must not be empty");
  for (double p : leg_phases) {
    if (!(p >= 0.0 && p < 1.0)) bad("leg_phases entry", p, "in [0, 1)");
  }
  if (!(swing_height_m >= 0.0 && swing_height_m <= 1.0)) {
    bad("swing_height_m", swing_height_m, "in [0, 1]");
  }
  if (!(amplitude >= 0.0 && amplitude <= 3.0)) bad("amplitude", amplitude, "in [0, 3]");
  if (!(body_bob_m >= 0.0 && body_bob_m <= 0.3)) bad("body_bob_m", body_bob_m, "in [0, 0.3]");
  if (!(std::abs(turn_rate_rad_per_s) <= 3.0)) {
    bad("turn_rate_rad_per_s", turn_rate_rad_per_s, "in [-3, 3]");
  }
  if (!(max_leg_extension > 0.5 && max_leg_extension < 1.0)) {
    bad("max_leg_extension", max_leg_extension, "in (0.5, 1)");
  }
}

std::vector<Pose> GenerateGait(const Creature& creature, const GaitOptions& o,
                               GaitSummary* summary) {
  o.Check();
  const Skeleton& sk = creature.skeleton;
  const bool quad = creature.kind == CreatureKind::kQuadruped;
  const int num_legs = static_cast<int>(creature.legs.size());
  if (static_cast<int>(o.leg_phases.size()) != num_legs) {
    Fail("leg_phases has " + std::to_string(o.leg_phases.size()) + " entries, the " +
         creature.name + " has " + std::to_string(num_legs) + " legs");
  }
  // Validates that the style suits the creature.
  GaitOptions::ForStyle(o.style, creature.kind);

  const double f = o.stride_frequency_hz;
  const double stride = o.stride_length_m();
  const double duty = o.duty_factor;
  const double amp = o.amplitude;
  const bool gallop = o.style == GaitStyle::kGallop;
  const bool run = o.style == GaitStyle::kRun;
  auto rest = [&](int j) -> Vector3d { return sk.rest_positions_m.col(j); };

  // Leg geometry and the crouch that keeps the stance reachable.
  struct LegGeometry {
    int hip, mid, knee = -1, foot;  // knee: procedural middle joint (quadruped cannon)
    Vector3d neutral;               // foot joint in the heading frame at mid-stance
    double reach;
  };
  std::vector<LegGeometry> legs(num_legs);
  const double pitch_amp = amp * (gallop ? 0.05 : 0.01);
  double crouch = 0.0;
  for (int i = 0; i < num_legs; ++i) {
    const std::vector<int>& js = creature.legs[i].joints;
    LegGeometry& g = legs[i];
    g.hip = js[0];
    g.mid = js[1];
    g.foot = js.back();
    if (js.size() == 4) g.knee = js[2];
    g.reach = (rest(g.mid) - rest(g.hip)).norm() + (rest(g.foot) - rest(g.mid)).norm();
    // Mid-stance: the foot under the hip (sideways at its rest offset), at its stance height.
    g.neutral = Vector3d(rest(g.foot).x(), creature.foot_heights_m[i], rest(g.hip).z());
    const double excursion = 0.5 * stride * duty;
    const double dy_rest = rest(g.hip).y() - creature.foot_heights_m[i];
    const double lever = std::abs(rest(g.hip).z() - rest(0).z());
    const double dy_max =
        std::sqrt(std::max(0.0, std::pow(o.max_leg_extension * g.reach, 2) -
                                    excursion * excursion));
    crouch = std::max(crouch, dy_rest - dy_max + o.body_bob_m + pitch_amp * lever);
  }
  crouch = std::max(0.0, crouch);

  // Plant of leg i in its gait cycle n: ground point (world) and heading yaw.
  auto plant = [&](int i, long n, double* yaw) -> Vector3d {
    const double t_mid = (n + o.leg_phases[i] + 0.5 * duty) / f;
    const PathPoint p = PathAt(o, t_mid);
    *yaw = p.yaw;
    return HeadingFrame(p) * legs[i].neutral;
  };

  GaitSummary local;
  GaitSummary& s = summary ? *summary : local;
  s = GaitSummary();
  s.stride_length_m = stride;
  s.crouch_m = crouch;
  std::vector<Pose> poses;
  poses.reserve(o.num_frames);
  const int nj = sk.num_joints();
  auto J = [&](const std::string& name) { return sk.FindJoint(name).value_or(-1); };
  for (int frame = 0; frame < o.num_frames; ++frame) {
    const double t = o.start_time_s + frame / o.rate_hz;
    const double phi = kTwoPi * f * t;
    Pose pose = RestPose(sk);
    const PathPoint path = PathAt(o, t);
    const double bob = o.body_bob_m * (gallop ? std::cos(phi) : std::cos(2.0 * phi));
    pose.world_from_root = HeadingFrame(path) * Rigid3(Quaterniond::Identity(),
                                                       Vector3d(0.0, bob - crouch, 0.0));
    auto set = [&](int j, const Quaterniond& q) {
      if (j >= 0) pose.local_rotations[j] = q;
    };
    // Secondary motion of the body.
    if (quad) {
      const double pitch = gallop ? pitch_amp * std::sin(phi) : pitch_amp * std::sin(2.0 * phi);
      const double lean = -0.5 * o.turn_rate_rad_per_s * o.speed_mps * 0.05;
      set(0, Rz(lean) * Rx(pitch));
      set(J("spine"), Rx(amp * (gallop ? 0.04 : 0.015) * std::sin(phi + 1.0)));
      set(J("chest"), Rx(amp * (gallop ? 0.05 : 0.02) * std::sin(phi + 2.0)) *
                          Ry(amp * 0.5 * o.turn_rate_rad_per_s * 0.3));
      const double nod = gallop ? 0.12 * std::sin(phi + 0.6) : 0.06 * std::sin(2.0 * phi + 0.6);
      set(J("neck"), Rx(amp * nod));
      set(J("neck2"), Rx(amp * 0.7 * nod + amp * 0.05));
      set(J("head"), Rx(-amp * 1.2 * nod - amp * 0.05));
      const double lift = o.style == GaitStyle::kWalk ? 0.0 : -0.35;
      for (int k = 1; k <= 3; ++k) {
        set(J("tail" + std::to_string(k)),
            Ry(amp * 0.12 * k * std::sin(phi - 0.7 * k)) *
                Rx(amp * (k == 1 ? lift : 0.3 * lift * std::cos(phi - k))));
      }
    } else {
      const double twist = amp * (run ? 0.12 : 0.08) * std::sin(phi);
      const double lean = -0.6 * o.turn_rate_rad_per_s * o.speed_mps * 0.1;
      set(0, Ry(twist) * Rz(lean + amp * 0.03 * std::sin(phi)) * Rx(amp * (run ? 0.12 : 0.03)));
      set(J("spine"), Ry(-0.4 * twist) * Rx(amp * 0.02 * std::sin(2.0 * phi)));
      set(J("chest"), Ry(-0.8 * twist) * Rx(amp * 0.03 * std::sin(2.0 * phi + 0.5)));
      set(J("neck"), Ry(0.6 * twist));
      set(J("head"), Rx(-amp * (run ? 0.1 : 0.02) + amp * 0.04 * std::sin(2.0 * phi)));
      // Arms swing against the legs of the same side; elbows bent more when running.
      for (size_t a = 0; a < creature.arms.size() && a < legs.size(); ++a) {
        const std::vector<int>& js = creature.arms[a].joints;
        const double leg_phase = kTwoPi * (f * t - o.leg_phases[a]);
        const double swing = amp * (run ? 0.6 : 0.35) * std::cos(leg_phase);
        set(js[0], Rx(swing) * Rz((a == 0 ? 1.0 : -1.0) * 0.05 * amp));
        const Vector3d elbow_axis = sk.flexion_axes.col(js[1]);
        const double bend = amp * ((run ? 1.3 : 0.35) + 0.15 * std::sin(leg_phase + 0.8));
        set(js[1], Quaterniond(AngleAxisd(bend, elbow_axis)));
        set(js[2], Quaterniond(AngleAxisd(amp * 0.1 * std::sin(leg_phase), elbow_axis)));
      }
    }

    // Legs: foot targets, then inverse kinematics in the parent's frame.
    std::vector<Rigid3> world = WorldFromJoints(sk, pose);
    s.stance.emplace_back(num_legs, false);
    std::vector<Vector3d> targets(num_legs);
    for (int i = 0; i < num_legs; ++i) {
      const LegGeometry& g = legs[i];
      const double cycle = f * t - o.leg_phases[i];
      const long n = static_cast<long>(std::floor(cycle));
      const double p = cycle - n;
      double yaw0 = 0.0, yaw1 = 0.0;
      Vector3d target;
      double foot_yaw, swing_u = -1.0;
      const Vector3d p0 = plant(i, n, &yaw0);
      if (p < duty) {
        target = p0;
        foot_yaw = yaw0;
        s.stance.back()[i] = true;
      } else {
        const Vector3d p1 = plant(i, n + 1, &yaw1);
        swing_u = (p - duty) / (1.0 - duty);
        const double w = SmoothStep(swing_u);
        target = (1.0 - w) * p0 + w * p1;
        target.y() += o.swing_height_m * std::sin(M_PI * swing_u);
        foot_yaw = (1.0 - w) * yaw0 + w * yaw1;
      }
      targets[i] = target;
      const double lift = swing_u >= 0.0 ? std::sin(M_PI * swing_u) : 0.0;
      const bool front = quad && i < 2;
      // Procedural knee (carpus folds back, hock swings the cannon forward) and foot pitch.
      double kappa = 0.0, foot_pitch = 0.0;
      if (quad) {
        kappa = front ? 1.3 * lift * amp : -0.5 * lift * amp;
        foot_pitch = (front ? 0.9 : 0.7) * lift * amp;
      } else {
        foot_pitch = -0.3 * lift * amp;
      }
      const int parent = sk.parents[g.hip];
      const Rigid3& world_from_parent = world[parent];
      const Vector3d d = world_from_parent.Inverse() * target - (rest(g.hip) - rest(parent));
      const Vector3d d0 = rest(g.foot) - rest(g.hip);
      const double psi = std::atan2(d.x(), -d.y()) - std::atan2(d0.x(), -d0.y());
      const Vector3d dp = YZ(Rz(-psi) * d);
      const Vector3d u0 = YZ(rest(g.mid) - rest(g.hip));
      Vector3d l0;
      if (g.knee >= 0) {
        l0 = YZ((rest(g.knee) - rest(g.mid)) + Rx(kappa) * (rest(g.foot) - rest(g.knee)));
      } else {
        l0 = YZ(rest(g.foot) - rest(g.mid));
      }
      const double a = u0.norm(), b = l0.norm();
      const double c = std::clamp(dp.norm(), std::abs(a - b) + 1e-9, (a + b) * (1.0 - 1e-9));
      const double cos_gamma = std::clamp((a * a + b * b - c * c) / (2.0 * a * b), -1.0, 1.0);
      const double gamma = std::acos(cos_gamma);
      const double phi0 = AngleAboutX(u0, l0);
      const double sign = phi0 >= 0.0 ? 1.0 : -1.0;
      const double beta = sign * (M_PI - gamma) - phi0;
      const Vector3d w_vec = u0 + Rx(beta) * l0;
      const double alpha = AngleAboutX(w_vec, dp);
      const Quaterniond q_hip = Rz(psi) * Rx(alpha);
      const Quaterniond q_mid = Rx(beta);
      const Quaterniond q_knee = Rx(kappa);
      set(g.hip, q_hip);
      set(g.mid, q_mid);
      Quaterniond foot_parent_rotation = world_from_parent.rotation * q_hip * q_mid;
      if (g.knee >= 0) {
        set(g.knee, q_knee);
        foot_parent_rotation = foot_parent_rotation * q_knee;
      }
      set(g.foot, foot_parent_rotation.conjugate() * Ry(foot_yaw) * Rx(foot_pitch));
    }
    // Foot errors of the solved pose.
    world = WorldFromJoints(sk, pose);
    for (int i = 0; i < num_legs; ++i) {
      s.max_foot_error_m =
          std::max(s.max_foot_error_m, (world[legs[i].foot].translation - targets[i]).norm());
    }
    for (int j = 0; j < nj; ++j) pose.local_rotations[j].normalize();
    poses.push_back(std::move(pose));
  }
  return poses;
}

}  // namespace meshsteer::creatures
