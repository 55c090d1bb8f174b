#include "core/formats/bvh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

// Two joints and an End Site with hand-computed world positions per frame.
const char kTinyHierarchy[] =
    "HIERARCHY\n"
    "ROOT root\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "  JOINT child\n"
    "  {\n"
    "    OFFSET 1 0 0\n"
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    End Site\n"
    "    {\n"
    "      OFFSET 0 2 0\n"
    "    }\n"
    "  }\n"
    "}\n";

std::string TinyBvh() {
  return std::string(kTinyHierarchy) +
         "MOTION\n"
         "Frames: 4\n"
         "Frame Time: 0.1\n"
         "0 0 0 0 0 0 0 0 0\n"
         "10 20 30 90 0 0 0 0 0\n"  // root moved and turned 90 deg about z
         "0 0 0 0 0 0 90 0 0\n"     // child turned 90 deg about z
         "0 0 0 90 0 90 0 0 0\n";   // root: Rz(90) then Rx(90) about the new x (intrinsic)
}

void ExpectNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  EXPECT_LT((a - b).norm(), 1e-12) << a.transpose() << " vs " << b.transpose();
}

TEST(Bvh, ForwardKinematicsMatchesHandComputedPositions) {
  BvhReadOptions options;
  options.scale_m = 1.0;
  BvhInfo info;
  const MarkerTrajectories m = ParseBvh(TinyBvh(), "tiny.bvh", options, &info);
  EXPECT_EQ(m.names(), (std::vector<std::string>{"root", "child", "child_end"}));
  ASSERT_EQ(m.num_frames(), 4);
  EXPECT_DOUBLE_EQ(m.rate_hz(), 10.0);
  EXPECT_EQ(info.num_joints, 2);
  EXPECT_EQ(info.num_end_sites, 1);
  EXPECT_EQ(info.num_channels, 9);
  EXPECT_EQ(info.max_depth, 3);
  // Frame 0: rest pose.
  ExpectNear(m.position(0, 0), {0, 0, 0});
  ExpectNear(m.position(0, 1), {1, 0, 0});
  ExpectNear(m.position(0, 2), {1, 2, 0});
  // Frame 1: Rz(90) maps x -> y, y -> -x.
  ExpectNear(m.position(1, 0), {10, 20, 30});
  ExpectNear(m.position(1, 1), {10, 21, 30});
  ExpectNear(m.position(1, 2), {8, 21, 30});
  // Frame 2: only the child turns.
  ExpectNear(m.position(2, 1), {1, 0, 0});
  ExpectNear(m.position(2, 2), {-1, 0, 0});
  // Frame 3: R = Rz(90) * Rx(90): child offset (1,0,0) -> (0,1,0); end offset (0,2,0) ->
  // Rx: (0,0,2) -> Rz: (0,0,2). (Extrinsic order would give (-2,1,0).)
  ExpectNear(m.position(3, 1), {0, 1, 0});
  ExpectNear(m.position(3, 2), {0, 1, 2});
}

TEST(Bvh, ScaleIsAppliedOrGuessed) {
  BvhReadOptions options;
  options.scale_m = 0.01;
  const MarkerTrajectories cm = ParseBvh(TinyBvh(), "tiny.bvh", options);
  ExpectNear(cm.position(1, 2), {0.08, 0.21, 0.30});
  BvhInfo info;
  const MarkerTrajectories guessed = ParseBvh(TinyBvh(), "tiny.bvh", {}, &info);
  EXPECT_TRUE(info.scale_guessed);
  EXPECT_DOUBLE_EQ(info.rest_size_units, 2.0);
  EXPECT_EQ(info.scale_m, 1.0);  // a 2-unit skeleton is nearest a human in metres
  EXPECT_NE(guessed.description.find("units guessed"), std::string::npos);
}

TEST(Bvh, ScaleGuessRule) {
  std::string unit;
  EXPECT_EQ(GuessBvhScale(1.8, &unit), 1.0);
  EXPECT_EQ(unit, "m");
  EXPECT_EQ(GuessBvhScale(170.0), 0.01);
  EXPECT_EQ(GuessBvhScale(1750.0), 0.001);
  EXPECT_EQ(GuessBvhScale(68.0), 0.0254);
  EXPECT_DOUBLE_EQ(GuessBvhScale(30.0), 0.0254 / 0.45);
  EXPECT_EQ(GuessBvhScale(0.0), 1.0);
}

TEST(Bvh, NamesWithSpacesBracesOnTheSameLineAndDuplicates) {
  const std::string bvh =
      "HIERARCHY\nROOT Bip01 Pelvis {\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition "
      "Zposition\n JOINT Bip01 L Thigh {\n  OFFSET 0 -1 0\n  End Site {\n   OFFSET 0 -1 0\n  }\n"
      " }\n JOINT Bip01 L Thigh {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: "
      "0.0333333\n1 2 3\n";
  BvhReadOptions options;
  options.scale_m = 1.0;
  const MarkerTrajectories m = ParseBvh(bvh, "names.bvh", options);
  EXPECT_EQ(m.names(), (std::vector<std::string>{"Bip01 Pelvis", "Bip01 L Thigh",
                                                 "Bip01 L Thigh_end", "Bip01 L Thigh#2"}));
  EXPECT_DOUBLE_EQ(m.rate_hz(), 30.0);
  ExpectNear(m.position(0, 2), {1, 0, 3});
}

TEST(Bvh, HostileInputIsAnInputErrorWithLine) {
  const std::string motion = "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n";
  // Deep nesting: 1000 levels are accepted, 1001 are not.
  auto nested = [](int depth) {
    std::string s = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n";
    for (int d = 1; d < depth; ++d) s += "JOINT j" + std::to_string(d) + "\n{\nOFFSET 0 0 1\n";
    for (int d = 0; d < depth; ++d) s += "}\n";
    return s + "MOTION\nFrames: 1\nFrame Time: 0.1\n0\n";
  };
  BvhInfo info;
  EXPECT_EQ(ParseBvh(nested(1000), "deep.bvh", {}, &info).num_markers(), 1000);
  EXPECT_EQ(info.max_depth, 1000);
  EXPECT_INPUT_ERROR(ParseBvh(nested(1001), "deep.bvh"), "deeper than 1000");
  EXPECT_INPUT_ERROR(ParseBvh(nested(1001), "deep.bvh"), "deep.bvh: line 3003");
  // Huge Frames count against little data.
  const std::string huge = std::string(kTinyHierarchy) +
                           "MOTION\nFrames: 2000000000\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n";
  EXPECT_INPUT_ERROR(ParseBvh(huge, "huge.bvh"), "huge.bvh: line 17: 'Frames: 2000000000'");
  EXPECT_INPUT_ERROR(ParseBvh(huge, "huge.bvh"), "truncated");
  EXPECT_INPUT_ERROR(
      ParseBvh(std::string(kTinyHierarchy) + "MOTION\nFrames: 0\nFrame Time: 0.1\n1 2 3\n", "x"),
      "line 19: more frame lines");
  // Missing channel names.
  std::string missing = kTinyHierarchy;
  missing.replace(missing.find("Zrotation Xrotation Yrotation"), 29, "Zrotation");
  EXPECT_INPUT_ERROR(ParseBvh(missing + motion, "m.bvh"),
                     "m.bvh: line 9: CHANNELS 3 lists only 1 channel names");
  // A frame line with too few numbers, a bad number, bad headers.
  EXPECT_INPUT_ERROR(ParseBvh(std::string(kTinyHierarchy) +
                                  "MOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n1 2\n",
                              "f.bvh"),
                     "line 20: frame 2: expected 9 numbers");
  EXPECT_INPUT_ERROR(ParseBvh(std::string(kTinyHierarchy) +
                                  "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 x 0 0 0 0\n",
                              "f.bvh"),
                     "line 19: frame 1, number 5: expected a finite number, found 'x'");
  EXPECT_INPUT_ERROR(
      ParseBvh(std::string(kTinyHierarchy) + "MOTION\nFrames: 1\nFrame Time: 0\n", "f.bvh"),
      "line 18: expected 'Frame Time: SECONDS'");
  EXPECT_INPUT_ERROR(ParseBvh(std::string(kTinyHierarchy) + "MOTION\nFrame: 1\n", "f.bvh"),
                     "line 17: expected 'Frames: N'");
  EXPECT_INPUT_ERROR(ParseBvh(std::string(kTinyHierarchy), "f.bvh"), "without a MOTION");
  EXPECT_INPUT_ERROR(ParseBvh("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n" + motion, "f.bvh"),
                     "line 5: missing '}' of 'a' (opened on line 2)");
  EXPECT_INPUT_ERROR(ParseBvh("HIERARCHY\nROOT a\n{\nOFFSET 0 0\n}\n" + motion, "f.bvh"),
                     "line 4: OFFSET needs 3 finite numbers, found '}'");
  EXPECT_INPUT_ERROR(ParseBvh("HIERARCHY\nROOT a\n{\nCHANNELS 1 Xrotation\n}\n" + motion, "f.bvh"),
                     "line 2: 'a' has no OFFSET");
  EXPECT_INPUT_ERROR(ParseBvh("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 7\n}\n" + motion, "f"),
                     "line 5: CHANNELS: expected a channel count 0..6");
  EXPECT_INPUT_ERROR(ParseBvh("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 2 Xrotation "
                              "Xrotation\n}\n" +
                                  motion,
                              "f"),
                     "listed twice");
  EXPECT_INPUT_ERROR(ParseBvh("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nFOO\n}\n" + motion, "f"),
                     "line 5: unexpected 'FOO'");
  EXPECT_INPUT_ERROR(ParseBvh("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n}\n" + motion, "f"),
                     "no CHANNELS");
  EXPECT_INPUT_ERROR(ParseBvh("HIERARCHY\nROOT\n{\n" + motion, "f"),
                     "line 2: 'ROOT' without a name");
  EXPECT_INPUT_ERROR(ParseBvh("ROOT a\n" + motion, "f"), "line 1: not a BVH file");
  EXPECT_INPUT_ERROR(ParseBvh("", "f"), "without a MOTION");
  BvhReadOptions bad;
  bad.scale_m = -1;
  EXPECT_INPUT_ERROR(ParseBvh(TinyBvh(), "f", bad), "skeleton scale");
  // Values so large that scaled positions overflow.
  BvhReadOptions km;
  km.scale_m = 1000;
  EXPECT_INPUT_ERROR(ParseBvh(std::string(kTinyHierarchy) +
                                  "MOTION\nFrames: 1\nFrame Time: 0.1\n1e308 0 0 0 0 0 0 0 0\n",
                              "f.bvh", km),
                     "line 19: frame 1: position of 'root' is not finite");
}

TEST(Bvh, CmuWalk) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "cmu-mocap/131_01.bvh");
  BvhInfo info;
  const MarkerTrajectories m = ReadBvh(path.string(), {}, &info);
  std::cout << m.description << "\n";
  // shared/data README's "30 joints" counts the JOINT entries; with the ROOT there are 31
  // joints, and 7 End Sites: 38 markers, 6 + 30 * 3 = 96 channels.
  EXPECT_EQ(info.num_joints, 31);
  EXPECT_EQ(info.num_end_sites, 7);
  EXPECT_EQ(m.num_markers(), 38);
  EXPECT_EQ(info.num_channels, 96);
  EXPECT_EQ(m.num_frames(), 994);
  EXPECT_EQ(m.rate_hz(), 120.0);
  EXPECT_EQ(m.CountValid(), 994 * 38);
  EXPECT_TRUE(info.scale_guessed);
  EXPECT_DOUBLE_EQ(info.scale_m, 0.0254 / 0.45);  // CMU units
  const int head = *m.FindMarker("Head_end");
  const int hips = *m.FindMarker("Hips");
  const int ltoe = *m.FindMarker("LeftToe_end");
  const int rtoe = *m.FindMarker("RightToe_end");
  // y-up. Height = head End Site over the lower of the two toe End Sites.
  auto height = [&](int f) {
    return m.position(f, head).y() - std::min(m.position(f, ltoe).y(), m.position(f, rtoe).y());
  };
  double min_height = 1e9, max_height = -1e9, min_foot = 1e9, max_low_foot = -1e9;
  double min_hips = 1e9, max_hips = -1e9;
  for (int f = 0; f < m.num_frames(); ++f) {
    const double low_foot = std::min(m.position(f, ltoe).y(), m.position(f, rtoe).y());
    min_height = std::min(min_height, height(f));
    max_height = std::max(max_height, height(f));
    min_foot = std::min(min_foot, low_foot);
    max_low_foot = std::max(max_low_foot, low_foot);
    min_hips = std::min(min_hips, m.position(f, hips).y());
    max_hips = std::max(max_hips, m.position(f, hips).y());
  }
  const Eigen::Vector3d travel = m.position(993, hips) - m.position(0, hips);
  std::cout << "frame 1 height " << height(0) << " m; head-over-lower-foot " << min_height << " .. "
            << max_height << " m; lower foot y " << min_foot << " .. " << max_low_foot
            << " m; hips y " << min_hips << " .. " << max_hips << " m; hips travel (x,z) "
            << travel.x() << ", " << travel.z() << " m; rest size " << info.rest_size_units
            << " units\n";
  // Standing at the start: the head End Site (the top of the CMU head bone, a little below the
  // crown) 1.3-1.9 m above the floor; the subject crouches in the middle of the take (hips down
  // to about 0.5 m), so only the upper bound holds for all frames.
  EXPECT_GT(height(0), 1.3);
  EXPECT_LT(height(0), 1.9);
  EXPECT_LT(max_height, 1.9);
  EXPECT_GT(min_height, 0.6);
  // The lower foot stays near the floor the whole time.
  EXPECT_GT(min_foot, -0.10);
  EXPECT_LT(max_low_foot, 0.15);
  EXPECT_GT(max_hips, 0.85);
  EXPECT_LT(max_hips, 1.10);
  EXPECT_GT(min_hips, 0.40);
  // "Start, walk, stop": the hips travel more than a metre over the floor.
  EXPECT_GT(std::hypot(travel.x(), travel.z()), 1.0);
}

TEST(Bvh, BrokenFilesGiveInputErrorOnly) {
  std::vector<std::string> bases = {TinyBvh()};
  const std::filesystem::path real = testing::SharedDataPath("cmu-mocap/131_01.bvh");
  if (!real.empty()) {
    const std::vector<std::uint8_t> b = testing::ReadFileBytes(real);
    // The hierarchy and the first frames (the full file makes each variant slow).
    bases.emplace_back(b.begin(), b.begin() + std::min<std::size_t>(b.size(), 12000));
    std::string& s = bases.back();
    s = s.substr(0, s.rfind('\n') + 1);
    const std::size_t frames = s.find("Frames: 994");
    const std::size_t data = s.find('\n', s.find("Frame Time")) + 1;
    const std::size_t lines = std::count(s.begin() + data, s.end(), '\n');
    s.replace(frames, 11, "Frames: " + std::to_string(lines));
    BvhInfo info;
    EXPECT_EQ(ParseBvh(s, "head.bvh", {}, &info).num_markers(), 38);
  }
  int failures = 0;
  for (const std::string& base : bases) {
    const std::vector<std::uint8_t> bytes(base.begin(), base.end());
    for (const testing::BrokenFile& b :
         testing::MakeBrokenVariants(bytes, 400, testing::TestSeed())) {
      try {
        ParseBvh(std::string(b.bytes.begin(), b.bytes.end()), "broken.bvh");
      } catch (const InputError&) {
        ++failures;
      } catch (const std::exception& e) {
        ADD_FAILURE() << b.label << ": unexpected exception " << e.what();
      }
    }
  }
  EXPECT_GT(failures, 0);
}

}  // namespace
}  // namespace meshsteer
