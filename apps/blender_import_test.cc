// Real clients (issue 7): meshsteer's .glb, OBJ frames and PC2 cache import into Blender
// (Debian's blender 3.4, headless) and the glTF animation renders a frame with Cycles. Skips
// with a message where Blender is not installed.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

// Parses "BLENDER_CHECK <what> key=value ..." lines into what -> key -> value.
std::map<std::string, std::map<std::string, std::string>> ParseChecks(const std::string& log) {
  std::map<std::string, std::map<std::string, std::string>> checks;
  std::istringstream lines(log);
  for (std::string line; std::getline(lines, line);) {
    const auto at = line.find("BLENDER_CHECK ");
    if (at == std::string::npos) continue;
    std::istringstream words(line.substr(at + 14));
    std::string what, kv;
    words >> what;
    while (words >> kv) {
      const auto eq = kv.find('=');
      if (eq != std::string::npos) checks[what][kv.substr(0, eq)] = kv.substr(eq + 1);
    }
  }
  return checks;
}

std::string Slurp(const fs::path& p) { return testing::ReadTextFile(p); }

TEST(Blender, ImportsGlbObjFramesAndPc2AndRendersAFrame) {
  if (std::system("command -v blender >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "blender is not installed (apt-get install blender): the Blender import check "
                    "did not run";
  }
  testing::TempDir dir;
  const fs::path out = dir / "demo";
  const std::string demo = std::string("'") + MESHSTEER_BINARY + "' demo --formats-only -o '" + out.string() +
                           "' >'" + (dir / "demo.log").string() + "' 2>&1";
  ASSERT_EQ(std::system(demo.c_str()), 0) << Slurp(dir / "demo.log");
  const fs::path log = dir / "blender.log";
  const std::string cmd = "blender -b --factory-startup --python '" MESHSTEER_BLENDER_SCRIPT "' -- '" +
                          (out / "tube.glb").string() + "' '" + (out / "tube_obj").string() + "' '" +
                          (out / "tube.pc2").string() + "' '" + (out / "tube_base.obj").string() + "' '" +
                          (dir / "render.png").string() + "' >'" + log.string() + "' 2>&1";
  const int status = std::system(cmd.c_str());
  const std::string text = Slurp(log);
  ASSERT_EQ(status, 0) << text;
  const auto checks = ParseChecks(text);
  ASSERT_EQ(checks.count("glb"), 1u) << text;
  ASSERT_EQ(checks.count("render"), 1u) << text;
  ASSERT_EQ(checks.count("obj"), 1u) << text;
  ASSERT_EQ(checks.count("pc2"), 1u) << text;
  // The tube: 962 vertices, 48 frames = 48 shape keys + Basis, one action.
  const auto& glb = checks.at("glb");
  EXPECT_EQ(glb.at("objects"), "1");
  EXPECT_EQ(glb.at("vertices"), "962");
  EXPECT_EQ(glb.at("shape_keys"), "49");
  EXPECT_EQ(glb.at("actions"), "1");
  EXPECT_GT(std::stod(glb.at("moved")), 0.05) << "the imported animation does not move";
  const auto& render = checks.at("render");
  EXPECT_EQ(render.at("width"), "160");
  EXPECT_GT(std::stod(render.at("max")) - std::stod(render.at("min")), 0.05) << "the render is blank";
  EXPECT_TRUE(fs::exists(dir / "render.png"));
  EXPECT_EQ(checks.at("obj").at("files"), "48");
  EXPECT_EQ(checks.at("obj").at("vertex_counts"), "962");
  EXPECT_EQ(checks.at("pc2").at("vertices"), "962");
  EXPECT_GT(std::stod(checks.at("pc2").at("moved")), 0.05) << "the PC2 cache does not move the mesh";
}

}  // namespace
}  // namespace meshsteer
