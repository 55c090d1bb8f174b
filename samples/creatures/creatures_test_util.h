// Test support: default creatures built once per test binary (they take about a second each).
#ifndef MESHSTEER_SAMPLES_CREATURES_CREATURES_TEST_UTIL_H_
#define MESHSTEER_SAMPLES_CREATURES_CREATURES_TEST_UTIL_H_

#include "samples/creatures/creature.h"

namespace meshsteer::creatures::testing {

inline const Creature& DefaultQuadruped() {
  static const Creature* horse = new Creature(MakeQuadruped(QuadrupedOptions()));
  return *horse;
}

inline const Creature& DefaultBiped() {
  static const Creature* biped = new Creature(MakeBiped(BipedOptions()));
  return *biped;
}

inline const Creature& DefaultCreature(CreatureKind kind) {
  return kind == CreatureKind::kQuadruped ? DefaultQuadruped() : DefaultBiped();
}

}  // namespace meshsteer::creatures::testing

#endif  // MESHSTEER_SAMPLES_CREATURES_CREATURES_TEST_UTIL_H_
