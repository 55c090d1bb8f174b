// End-to-end tests of the meshsteer program: exit status, one-line errors, no partial output.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "apps/commands.h"
#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

struct RunResult {
  int status = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// Runs the meshsteer binary with `args` (shell-quoted by the caller).
RunResult RunMeshsteer(const testing::TempDir& dir, const std::string& args) {
  const std::string cmd = std::string("'") + MESHSTEER_BINARY + "' " + args + " >'" +
                          (dir / "stdout.txt").string() + "' 2>'" + (dir / "stderr.txt").string() +
                          "'";
  const int raw = std::system(cmd.c_str());
  RunResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = Slurp(dir / "stdout.txt");
  r.err = Slurp(dir / "stderr.txt");
  return r;
}

int CountLines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

TEST(Meshsteer, DemoWritesEveryFormatAndInfoReadsThem) {
  testing::TempDir dir;
  const std::string out = (dir / "demo").string();
  const RunResult demo = RunMeshsteer(dir, "demo -o '" + out + "'");
  ASSERT_EQ(demo.status, 0) << demo.err;
  for (const char* f : {"tube.glb", "tube.pc2", "tube_obj/000001.obj", "tube_ply/000048.ply",
                        "markers.c3d", "markers.trc", "markers.csv"}) {
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  }
  const RunResult info = RunMeshsteer(dir, "info '" + out + "/markers.c3d' '" + out + "/tube.glb' '" + out +
                                      "/tube_obj' '" + out + "/tube.pc2' --base-mesh '" + out +
                                      "/tube_base.obj'");
  ASSERT_EQ(info.status, 0) << info.err;
  EXPECT_NE(info.out.find("markers:   5"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("frames:    48"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("tip"), std::string::npos) << info.out;
}

TEST(Meshsteer, ConvertRoundTripsMarkersAndMeshes) {
  testing::TempDir dir;
  ASSERT_EQ(RunMeshsteer(dir, "demo -o '" + (dir / "d").string() + "'").status, 0);
  const std::string d = (dir / "d").string();
  ASSERT_EQ(RunMeshsteer(dir, "convert '" + d + "/markers.csv' '" + d + "/m2.c3d'").status, 0);
  ASSERT_EQ(RunMeshsteer(dir, "convert '" + d + "/m2.c3d' '" + d + "/m3.trc'").status, 0);
  const MarkerTrajectories a = ReadMarkers(d + "/markers.csv"), b = ReadMarkers(d + "/m3.trc");
  EXPECT_LT(MaxAbsDifference(a, b), 1e-6);  // float32 in C3D: micrometres at metre scale
  ASSERT_EQ(RunMeshsteer(dir, "convert '" + d + "/tube_obj' '" + d + "/t.glb'").status, 0);
  const RunResult back = RunMeshsteer(dir, "convert '" + d + "/t.glb' '" + d + "/t_frames' --format ply");
  ASSERT_EQ(back.status, 0) << back.err;
  EXPECT_TRUE(fs::exists(fs::path(d) / "t_frames" / "000048.ply"));
  // Refuses to overwrite without --force, replaces with it.
  const RunResult again = RunMeshsteer(dir, "convert '" + d + "/t.glb' '" + d + "/t_frames' --format ply");
  EXPECT_NE(again.status, 0);
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
  EXPECT_EQ(RunMeshsteer(dir, "convert '" + d + "/t.glb' '" + d + "/t_frames' --format ply --force").status, 0);
}

TEST(Meshsteer, BadInputGivesOneLineAndNoOutput) {
  testing::TempDir dir;
  ASSERT_EQ(RunMeshsteer(dir, "demo -o '" + (dir / "d").string() + "'").status, 0);
  // A truncated C3D file.
  auto bytes = testing::ReadFileBytes(dir / "d" / "markers.c3d");
  bytes.resize(bytes.size() / 3);
  testing::WriteFileBytes(dir / "broken.c3d", bytes);
  const RunResult r = RunMeshsteer(dir, "convert '" + (dir / "broken.c3d").string() + "' '" +
                                   (dir / "out.csv").string() + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("broken.c3d"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out.csv"));
  // A missing file, an unknown type.
  const RunResult missing = RunMeshsteer(dir, "info '" + (dir / "nope.trc").string() + "'");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.err.find("nope.trc"), std::string::npos) << missing.err;
  std::ofstream(dir / "x.unknown") << "hello";
  EXPECT_EQ(RunMeshsteer(dir, "info '" + (dir / "x.unknown").string() + "'").status, 1);
  // A multi-frame sequence cannot go into one OBJ file.
  const RunResult one = RunMeshsteer(dir, "convert '" + (dir / "d" / "tube.glb").string() + "' '" +
                                     (dir / "one.obj").string() + "'");
  EXPECT_EQ(one.status, 1);
  EXPECT_NE(one.err.find("folder"), std::string::npos) << one.err;
  EXPECT_FALSE(fs::exists(dir / "one.obj"));
}

TEST(Meshsteer, CommandLineErrorsAndReservedNames) {
  testing::TempDir dir;
  EXPECT_NE(RunMeshsteer(dir, "").status, 0);
  EXPECT_NE(RunMeshsteer(dir, "frobnicate").status, 0);
  EXPECT_EQ(RunMeshsteer(dir, "convert --help").status, 0);
  const RunResult train = RunMeshsteer(dir, "train --mesh x");
  EXPECT_EQ(train.status, 3);
  EXPECT_NE(train.err.find("not available"), std::string::npos);
}

TEST(Meshsteer, SynthWritesASceneAndRejectsBadSceneFiles) {
  testing::TempDir dir;
  const RunResult list = RunMeshsteer(dir, "synth --list");
  ASSERT_EQ(list.status, 0) << list.err;
  EXPECT_NE(list.out.find("horse-trot-3cam"), std::string::npos);
  const std::string out = (dir / "scene").string();
  const RunResult r = RunMeshsteer(dir, "synth --preset smoke-tiny -o '" + out + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"cam0.avi", "cam1_timestamps.csv", "rig.yaml", "mesh/000001.obj",
                        "markers.csv", "markers.yaml", "truth2d/cam0.csv", "README.md"}) {
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  }
  // The scene's files read back through the other commands.
  const RunResult info = RunMeshsteer(dir, "info '" + out + "/markers.csv' '" + out + "/rig.yaml' '" + out + "/mesh'");
  EXPECT_EQ(info.status, 0) << info.err;
  std::ofstream(dir / "bad.yaml") << "preset: smoke-tiny\nfps: -30\n";
  const RunResult bad = RunMeshsteer(dir, "synth --scene '" + (dir / "bad.yaml").string() + "' -o '" + (dir / "b").string() + "'");
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find("fps"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "b"));
  EXPECT_EQ(RunMeshsteer(dir, "synth --preset no-such-preset -o '" + (dir / "c").string() + "'").status, 1);
}

TEST(Meshsteer, EvalComparesSequences) {
  testing::TempDir dir;
  ASSERT_EQ(RunMeshsteer(dir, "demo -o '" + (dir / "d").string() + "'").status, 0);
  const std::string d = (dir / "d").string();
  const RunResult same = RunMeshsteer(dir, "eval --truth '" + d + "/tube_obj' --pred '" + d + "/tube.glb' --json");
  ASSERT_EQ(same.status, 0) << same.err;
  EXPECT_NE(same.out.find("rms_percent"), std::string::npos) << same.out;
  const RunResult mismatch = RunMeshsteer(dir, "eval --truth '" + d + "/tube_obj' --pred '" + d + "/tube_base.obj'");
  EXPECT_EQ(mismatch.status, 1);
}

TEST(Commands, ClassifyPath) {
  testing::TempDir dir;
  EXPECT_EQ(ClassifyPath("a.C3D"), FileKind::kMarkers);
  EXPECT_EQ(ClassifyPath("a.glb"), FileKind::kMesh);
  EXPECT_EQ(ClassifyPath(dir.path().string()), FileKind::kMesh);
  EXPECT_EQ(ClassifyPath("rig.yaml"), FileKind::kRig);
  EXPECT_EQ(ClassifyPath("a.doc"), FileKind::kUnknown);
}

}  // namespace
}  // namespace meshsteer
