// Procedural gaits: per-frame poses of a creature walking, trotting, galloping or running.
//
// The body follows a ground path (straight along the rest heading +z, or a circle for a
// curved walk) at a constant speed. Each leg cycles with the stride frequency: a stance phase
// (duty factor) with the foot planted at a fixed ground point (no skating), and a swing phase
// that carries the foot to the next plant on an arc. Leg joint angles come from analytic
// two-bone inverse kinematics in the leg's sagittal plane (plus abduction), the foot stays level
// in stance; spine, neck, head, tail and arms oscillate with the stride. Everything is a
// deterministic, periodic function of time: with a straight path, frame f + rate/frequency is
// frame f moved forward by one stride length.
#ifndef MESHSTEER_SAMPLES_CREATURES_GAIT_H_
#define MESHSTEER_SAMPLES_CREATURES_GAIT_H_

#include <string>
#include <vector>

#include "samples/creatures/creature.h"
#include "samples/creatures/skeleton.h"

namespace meshsteer::creatures {

// Quadruped: walk, trot, gallop. Biped: walk, run, curved walk.
enum class GaitStyle { kWalk, kTrot, kGallop, kRun, kCurvedWalk };

std::string GaitStyleName(GaitStyle style);

struct GaitOptions {
  GaitStyle style = GaitStyle::kWalk;
  int num_frames = 120;
  double rate_hz = 30.0;  // frames per second
  double start_time_s = 0.0;
  double speed_mps = 1.5;           // forward speed of the root over the ground
  double stride_frequency_hz = 0.95;  // full gait cycles per second
  double duty_factor = 0.6;         // fraction of the cycle a foot is on the ground, (0, 1)
  // Phase of each leg's touch-down as a fraction of the cycle, in [0, 1). Quadruped order:
  // fl, fr, hl, hr; biped: l, r.
  std::vector<double> leg_phases = {0.25, 0.75, 0.0, 0.5};
  double swing_height_m = 0.12;  // peak lift of the foot joint in swing
  // Scale of the secondary motions (spine, neck, head, tail, arm swing); 0 = rigid body.
  double amplitude = 1.0;
  double body_bob_m = 0.02;      // vertical bob amplitude of the root
  // Yaw rate of the path (radians per second, positive turns towards +x, the creature's
  // left); 0 = straight.
  double turn_rate_rad_per_s = 0.0;
  // Legs are kept at most this fraction of their full reach in stance; the body lowers to
  // make the stride reachable.
  double max_leg_extension = 0.97;

  // Style defaults for the given creature kind (speed, frequency, duty, phases, amplitudes).
  // Throws InputError if the style does not fit the kind (trot/gallop: quadruped only; run and
  // curved walk: biped only).
  static GaitOptions ForStyle(GaitStyle style, CreatureKind kind);
  double stride_length_m() const { return speed_mps / stride_frequency_hz; }
  // Throws InputError naming the offending field.
  void Check() const;
};

struct GaitSummary {
  double stride_length_m = 0.0;
  double crouch_m = 0.0;  // how much the body was lowered to keep the stride reachable
  // Largest distance between a planned foot position and the one the legs reached
  // (0 unless a target was out of reach).
  double max_foot_error_m = 0.0;
  // Per frame and leg: true if the leg is in stance (foot planted).
  std::vector<std::vector<bool>> stance;
};

// Poses for frames 0 .. num_frames-1 at times start_time_s + f / rate_hz. Throws InputError
// if the options are invalid or do not fit the creature (style, number of leg phases).
std::vector<Pose> GenerateGait(const Creature& creature, const GaitOptions& options,
                               GaitSummary* summary = nullptr);

}  // namespace meshsteer::creatures

#endif  // MESHSTEER_SAMPLES_CREATURES_GAIT_H_
