#include "core/formats/marker_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

const MarkerFormat kAll[] = {MarkerFormat::kC3d,     MarkerFormat::kTrc, MarkerFormat::kCsv,
                             MarkerFormat::kVhdcCsv, MarkerFormat::kBvh, MarkerFormat::kAmc};

TEST(MarkerIo, FormatNames) {
  EXPECT_EQ(MarkerFormatName(MarkerFormat::kC3d), "c3d");
  EXPECT_EQ(MarkerFormatName(MarkerFormat::kTrc), "trc");
  EXPECT_EQ(MarkerFormatName(MarkerFormat::kCsv), "csv");
  EXPECT_EQ(MarkerFormatName(MarkerFormat::kVhdcCsv), "vhdc");
  EXPECT_EQ(MarkerFormatName(MarkerFormat::kBvh), "bvh");
  EXPECT_EQ(MarkerFormatName(MarkerFormat::kAmc), "amc");
  for (MarkerFormat f : kAll) EXPECT_EQ(MarkerFormatFromName(MarkerFormatName(f)), f);
  EXPECT_EQ(MarkerFormatFromName("TRC"), MarkerFormat::kTrc);
  EXPECT_FALSE(MarkerFormatFromName("obj").has_value());
  EXPECT_FALSE(MarkerFormatFromName("").has_value());
}

TEST(MarkerIo, FormatFromExtension) {
  EXPECT_EQ(MarkerFormatFromPath("a/b/walk.c3d"), MarkerFormat::kC3d);
  EXPECT_EQ(MarkerFormatFromPath("WALK.C3D"), MarkerFormat::kC3d);
  EXPECT_EQ(MarkerFormatFromPath("x.trc"), MarkerFormat::kTrc);
  EXPECT_EQ(MarkerFormatFromPath("x.tar.csv"), MarkerFormat::kCsv);
  EXPECT_EQ(MarkerFormatFromPath("Horse1_M1_trot1_kinematics.txt"), MarkerFormat::kVhdcCsv);
  EXPECT_EQ(MarkerFormatFromPath("131_01.bvh"), MarkerFormat::kBvh);
  EXPECT_EQ(MarkerFormatFromPath("HDM_dg_06-03_03_120.amc"), MarkerFormat::kAmc);
  EXPECT_FALSE(MarkerFormatFromPath("x.obj").has_value());
  EXPECT_FALSE(MarkerFormatFromPath("csv").has_value());
  EXPECT_FALSE(MarkerFormatFromPath("folder.c3d/file").has_value());
}

TEST(MarkerIo, WritableFormats) {
  EXPECT_TRUE(CanWriteMarkerFormat(MarkerFormat::kC3d));
  EXPECT_TRUE(CanWriteMarkerFormat(MarkerFormat::kTrc));
  EXPECT_TRUE(CanWriteMarkerFormat(MarkerFormat::kCsv));
  EXPECT_FALSE(CanWriteMarkerFormat(MarkerFormat::kVhdcCsv));
  EXPECT_FALSE(CanWriteMarkerFormat(MarkerFormat::kBvh));
  EXPECT_FALSE(CanWriteMarkerFormat(MarkerFormat::kAmc));
}

TEST(MarkerIo, OptionsCheck) {
  MarkerReadOptions o;
  EXPECT_EQ(o.Check(), "");
  o.rate_hz = -1;
  EXPECT_NE(o.Check().find("rate_hz"), std::string::npos);
  o.rate_hz = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(o.Check().find("rate_hz"), std::string::npos);
  o.rate_hz = 1e9;
  EXPECT_NE(o.Check().find("outside"), std::string::npos);
  o.rate_hz = 240;
  EXPECT_EQ(o.Check(), "");
  o.skeleton_scale_m = -0.01;
  EXPECT_NE(o.Check().find("skeleton_scale_m"), std::string::npos);
  o.skeleton_scale_m = std::numeric_limits<double>::infinity();
  EXPECT_NE(o.Check().find("skeleton_scale_m"), std::string::npos);
  o.skeleton_scale_m = 0.01;
  o.names = {"a", ""};
  EXPECT_NE(o.Check().find("empty"), std::string::npos);
  o.names = {"a", "b", "a"};
  EXPECT_NE(o.Check().find("twice"), std::string::npos);
  o.names = {"a", "b"};
  EXPECT_EQ(o.Check(), "");
}

MarkerTrajectories Synthetic() {
  MarkerTrajectories t({"LFHD", "RFHD", "C7"}, 30, 100.0);
  for (int f = 0; f < 30; ++f) {
    for (int m = 0; m < 3; ++m) {
      if ((f + m) % 9 == 4) continue;
      t.Set(f, m, Eigen::Vector3d(0.01 * f, 0.2 * m - 0.3, 1.5 + 0.001 * f * m));
    }
  }
  return t;
}

TEST(MarkerIo, WriteAndReadEveryWritableFormat) {
  testing::TempDir dir;
  const MarkerTrajectories a = Synthetic();
  for (const char* ext : {".csv", ".trc", ".c3d"}) {
    SCOPED_TRACE(ext);
    const std::string path = (dir / (std::string("walk") + ext)).string();
    WriteMarkers(path, a);
    const MarkerTrajectories b = ReadMarkers(path);
    // C3D stores 32-bit floats in mm: about 1e-7 m here.
    EXPECT_LE(MaxAbsDifference(a, b), std::string(ext) == ".c3d" ? 1e-6 : 1e-15);
    EXPECT_DOUBLE_EQ(b.rate_hz(), 100.0);
    EXPECT_EQ(b.CountValid(), a.CountValid());
  }
  // A forced format ignores the extension, both ways.
  const std::string odd = (dir / "walk.dat").string();
  WriteMarkers(odd, a, MarkerFormat::kTrc);
  MarkerReadOptions options;
  options.format = MarkerFormat::kTrc;
  EXPECT_LE(MaxAbsDifference(a, ReadMarkers(odd, options)), 1e-15);
}

TEST(MarkerIo, ErrorsAreInputErrors) {
  testing::TempDir dir;
  const MarkerTrajectories a = Synthetic();
  EXPECT_INPUT_ERROR(WriteMarkers((dir / "x.bvh").string(), a), "read only");
  EXPECT_INPUT_ERROR(WriteMarkers((dir / "x.txt").string(), a), "read only");
  EXPECT_INPUT_ERROR(WriteMarkers((dir / "x.amc").string(), a), "read only");
  EXPECT_INPUT_ERROR(WriteMarkers((dir / "x.obj").string(), a), "unknown marker file extension");
  EXPECT_INPUT_ERROR(ReadMarkers((dir / "x.obj").string()), "known: .c3d .trc");
  EXPECT_INPUT_ERROR(ReadMarkers((dir / "missing.csv").string()), "cannot open");
  MarkerReadOptions as_csv;
  as_csv.format = MarkerFormat::kCsv;
  EXPECT_INPUT_ERROR(ReadMarkers(dir.path().string(), as_csv), "folder");
  MarkerReadOptions bad;
  bad.rate_hz = -3;
  EXPECT_INPUT_ERROR(ReadMarkers((dir / "x.csv").string(), bad), "invalid read options");
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));  // nothing written on failure
}

TEST(MarkerIo, CsvWithoutTimeUsesTheGivenRate) {
  testing::TempDir dir;
  const std::string path = (dir / "no_time.csv").string();
  testing::WriteFileBytes(path, {'a', '.', 'x', ',', 'a', '.', 'y', ',', 'a', '.', 'z', '\n', '1',
                                 ',', '2', ',', '3', '\n'});
  EXPECT_INPUT_ERROR(ReadMarkers(path), "--rate");
  MarkerReadOptions options;
  options.rate_hz = 30;
  EXPECT_DOUBLE_EQ(ReadMarkers(path, options).rate_hz(), 30.0);
}

TEST(MarkerIo, RealVhdcNeedsRateAndTakesNames) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "vhdc-horse-markers/Horse1_M1_trot1_kinematics.txt");
  EXPECT_INPUT_ERROR(ReadMarkers(path.string()), "240 Hz");
  MarkerReadOptions options;
  options.rate_hz = 240;
  const MarkerTrajectories m = ReadMarkers(path.string(), options);
  EXPECT_EQ(m.num_frames(), 600);
  EXPECT_EQ(m.name(3), "hoof_fl");
  EXPECT_DOUBLE_EQ(m.timestamp_s(599), 599 / 240.0);
  options.names = {"H", "W", "S", "FL", "FR", "HL", "HR"};
  EXPECT_EQ(ReadMarkers(path.string(), options).name(6), "HR");
  options.names = {"H", "W"};
  EXPECT_INPUT_ERROR(ReadMarkers(path.string(), options), "2 names were given");
}

TEST(MarkerIo, RealBvhWithGivenScale) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "cmu-mocap/131_01.bvh");
  MarkerReadOptions options;
  options.skeleton_scale_m = 0.0254 / 0.45;
  const MarkerTrajectories given = ReadMarkers(path.string(), options);
  const MarkerTrajectories guessed = ReadMarkers(path.string());
  EXPECT_EQ(MaxAbsDifference(given, guessed), 0.0);
  options.skeleton_scale_m = 1.0;
  const MarkerTrajectories units = ReadMarkers(path.string(), options);
  EXPECT_NEAR(units.position(0, 0).y(), 16.9002, 1e-9);  // root Yposition of frame 1
}

TEST(MarkerIo, RealAmcFindsItsSkeletonAndNeedsRate) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "hdm05-mocap/HDM_dg_06-03_03_120.amc");
  EXPECT_INPUT_ERROR(ReadMarkers(path.string()), "120 Hz");
  MarkerReadOptions options;
  options.rate_hz = 120;
  const MarkerTrajectories m = ReadMarkers(path.string(), options);
  EXPECT_EQ(m.num_markers(), 31);
  EXPECT_EQ(m.num_frames(), 202);
  EXPECT_NE(m.description.find("HDM_dg.asf"), std::string::npos);
  options.asf_path = (path.parent_path() / "HDM_dg.asf").string();
  options.skeleton_scale_m = 1.0;
  const MarkerTrajectories units = ReadMarkers(path.string(), options);
  EXPECT_NEAR(units.position(0, 0).x(), 22.6974, 1e-9);  // root TX of frame 1
}

TEST(MarkerIo, RealC3dThroughTheDispatch) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "hdm05-mocap/HDM_dg_06-03_03_120.c3d");
  const MarkerTrajectories m = ReadMarkers(path.string());
  EXPECT_EQ(m.num_markers(), 44);
  EXPECT_DOUBLE_EQ(m.rate_hz(), 120.0);
  // Convert to TRC and CSV and back.
  testing::TempDir dir;
  for (const char* ext : {".trc", ".csv"}) {
    const std::string out = (dir / (std::string("dg") + ext)).string();
    WriteMarkers(out, m);
    const MarkerTrajectories back = ReadMarkers(out);
    EXPECT_LE(MaxAbsDifference(m, back), 1e-12) << ext;
    EXPECT_DOUBLE_EQ(back.rate_hz(), 120.0) << ext;
  }
}

}  // namespace
}  // namespace meshsteer
