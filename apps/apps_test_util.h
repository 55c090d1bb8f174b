// Helpers of the command tests that run the meshsteer binary (MESHSTEER_BINARY, defined per test
// target in apps/CMakeLists.txt) on scenes of the synthetic world.
#ifndef MESHSTEER_APPS_APPS_TEST_UTIL_H_
#define MESHSTEER_APPS_APPS_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tests/testing/testing.h"

namespace meshsteer::apps_testing {

inline std::string Q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

inline testing::ProgramResult Meshsteer(const std::filesystem::path& dir, const std::string& args) {
  return testing::RunProgram(dir, std::string("'") + MESHSTEER_BINARY + "' " + args);
}

// `meshsteer synth` of the scene file text `yaml` into dir/name (the YAML kept as dir/name.yaml).
inline void Synth(const std::filesystem::path& dir, const std::string& name, const std::string& yaml) {
  std::ofstream(dir / (name + ".yaml")) << yaml;
  const testing::ProgramResult r =
      Meshsteer(dir, "synth --scene " + Q(dir / (name + ".yaml")) + " -o " + Q(dir / name));
  ASSERT_EQ(r.status, 0) << name << ": " << r.err;
}

// The demo's model: the procedural horse's gallop (60 mesh frames) trained, not synchronised,
// with the markers of a 24 fps gallop (scenes dir/gallop and dir/gallop24), written to `model`.
inline void TrainGallopModel(const std::filesystem::path& dir, const std::filesystem::path& model) {
  Synth(dir, "gallop", "preset: horse-gallop-mesh\nframes: 60\n");
  Synth(dir, "gallop24", "preset: horse-gallop-mesh\nframes: 48\nfps: 24\n");
  const testing::ProgramResult r =
      Meshsteer(dir, "train --mesh " + Q(dir / "gallop" / "mesh") + " --markers " +
                         Q(dir / "gallop24" / "markers.csv") + " --spec " +
                         Q(dir / "gallop" / "marker_spec.yaml") + " -o " + Q(model));
  ASSERT_EQ(r.status, 0) << r.err;
}

}  // namespace meshsteer::apps_testing

#endif  // MESHSTEER_APPS_APPS_TEST_UTIL_H_
