#include "core/formats/marker_csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

// The message of the InputError `fn` throws ("" and a test failure if it throws nothing).
// Parse must either succeed or throw InputError, nothing else (a crash ends the test run).
template <typename Fn>
void ExpectSucceedsOrInputError(const std::string& label, Fn&& fn) {
  try {
    fn();
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    ADD_FAILURE() << label << ": unexpected exception " << e.what();
  }
}

std::string Bytes(const std::vector<std::uint8_t>& b) { return std::string(b.begin(), b.end()); }

TEST(MarkerCsv, ParsesTimeColumnAndMissingValues) {
  const std::string csv =
      "time,A.x,A.y,A.z,B.x,B.y,B.z\n"
      "0,1,2,3,4,5,6\n"
      "0.5,1.5,2.5,3.5,,,\n"
      "1.0,NaN,2,3,-4e-1,+5,6.25\n";
  const MarkerTrajectories m = ParseMarkerCsv(csv, "t.csv");
  ASSERT_EQ(m.num_frames(), 3);
  ASSERT_EQ(m.num_markers(), 2);
  EXPECT_EQ(m.names(), (std::vector<std::string>{"A", "B"}));
  EXPECT_DOUBLE_EQ(m.rate_hz(), 2.0);
  EXPECT_DOUBLE_EQ(m.timestamp_s(2), 1.0);
  EXPECT_EQ(m.position(0, 1), Eigen::Vector3d(4, 5, 6));
  EXPECT_TRUE(m.valid(1, 0));
  EXPECT_FALSE(m.valid(1, 1));  // empty cells: missing, not zero
  EXPECT_FALSE(m.valid(2, 0));  // NaN in one of three: the marker is missing
  EXPECT_EQ(m.position(2, 1), Eigen::Vector3d(-0.4, 5, 6.25));
  EXPECT_EQ(m.CountValid(), 4);
}

TEST(MarkerCsv, NoTimeColumnNeedsRate) {
  const std::string csv = "A.x,A.y,A.z\n1,2,3\n4,5,6\n";
  EXPECT_INPUT_ERROR(ParseMarkerCsv(csv, "t.csv"), "--rate");
  const MarkerTrajectories m = ParseMarkerCsv(csv, "t.csv", 100.0);
  EXPECT_EQ(m.num_frames(), 2);
  EXPECT_DOUBLE_EQ(m.rate_hz(), 100.0);
  EXPECT_DOUBLE_EQ(m.timestamp_s(1), 0.01);
  EXPECT_EQ(m.position(1, 0), Eigen::Vector3d(4, 5, 6));
}

TEST(MarkerCsv, AcceptsCrlfBomSpacesBlankLinesAndCase) {
  const std::string csv =
      "\xEF\xBB\xBFTime , A.X , A.Y , A.Z\r\n"
      "\r\n"
      " 0 , 1 , 2 , 3 \r\n"
      "0.01,nan,NAN,nAn\r\n"
      "0.02,4,5,6";  // no final line break
  const MarkerTrajectories m = ParseMarkerCsv(csv, "t.csv");
  ASSERT_EQ(m.num_frames(), 3);
  EXPECT_EQ(m.names(), std::vector<std::string>{"A"});
  EXPECT_EQ(m.position(0, 0), Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(m.valid(1, 0));
  EXPECT_EQ(m.position(2, 0), Eigen::Vector3d(4, 5, 6));
  EXPECT_DOUBLE_EQ(m.rate_hz(), 100.0);
}

TEST(MarkerCsv, MalformedInputNamesFileLineAndColumn) {
  const std::string head = "time,A.x,A.y,A.z\n0,1,2,3\n";
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0.1,1,2\n", "t.csv"), "t.csv: line 3");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0.1,1,2\n", "t.csv"), "found 3");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0.1,1,2,3,4\n", "t.csv"), "line 3");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0.1,1,2x,3\n", "t.csv"),
                     "line 3, column 3 'A.y': expected a number, found '2x'");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0.1,1,inf,3\n", "t.csv"), "infinite");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0.1,1,-Infinity,3\n", "t.csv"), "infinite");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0.1,1,1e999,3\n", "t.csv"), "column 3");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0.1,1,0x10,3\n", "t.csv"), "'0x10'");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0,4,5,6\n", "t.csv"), "line 3, column 1 'time'");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "0,4,5,6\n", "t.csv"), "must increase");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "-1,4,5,6\n", "t.csv"), "must increase");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + ",4,5,6\n", "t.csv"), "expected a finite time");
  EXPECT_INPUT_ERROR(ParseMarkerCsv(head + "nan,4,5,6\n", "t.csv"), "expected a finite time");
  // Header problems.
  EXPECT_INPUT_ERROR(ParseMarkerCsv("time,A.x,A.y,B.z\n", "t.csv"),
                     "line 1, column 4 'B.z': expected 'A.z'");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("time,A.x,A.y\n", "t.csv"), "x,y,z triples");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("time,A.y,A.x,A.z\n", "t.csv"), "expected NAME.x");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("time,A,B,C\n", "t.csv"), "expected NAME.x");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("time,.x,.y,.z\n", "t.csv"), "expected NAME.x");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("time,A.x,A.y,A.z,A.x,A.y,A.z\n", "t.csv"), "twice");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("time\n0\n", "t.csv"), "no marker columns");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("", "t.csv"), "empty file");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("\n \n", "t.csv"), "empty file");
  EXPECT_INPUT_ERROR(ParseMarkerCsv("A.x,A.y,A.z\n1,2,3\n", "t.csv", -5.0), "out of range");
}

TEST(MarkerCsv, DottedNamesSplitAtTheLastDot) {
  const MarkerTrajectories m =
      ParseMarkerCsv("time,Actor:L.FHD.x,Actor:L.FHD.y,Actor:L.FHD.z\n0,1,2,3\n", "t.csv");
  EXPECT_EQ(m.names(), std::vector<std::string>{"Actor:L.FHD"});
}

MarkerTrajectories SyntheticMarkers(int frames, int markers, double rate_hz) {
  std::vector<std::string> names;
  for (int m = 0; m < markers; ++m) names.push_back("M" + std::to_string(m) + ".tip");
  MarkerTrajectories t(names, frames, rate_hz);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < markers; ++m) {
      if ((f + 2 * m) % 7 == 3) continue;  // some missing values
      t.Set(f, m,
            Eigen::Vector3d(std::sin(0.1 * f + m) / 3.0, 1e-7 * f - 0.5 * m,
                            1.0 / (1.0 + f + m) + 12345.678901234567));
    }
  }
  return t;
}

TEST(MarkerCsv, RoundTripIsExactWithMissingValues) {
  const MarkerTrajectories a = SyntheticMarkers(50, 4, 120.0);
  const MarkerTrajectories b = ParseMarkerCsv(FormatMarkerCsv(a), "rt.csv");
  EXPECT_EQ(MaxAbsDifference(a, b), 0.0);
  EXPECT_EQ(a.CountValid(), b.CountValid());
  EXPECT_DOUBLE_EQ(b.rate_hz(), 120.0);
  for (int f = 0; f < a.num_frames(); ++f) EXPECT_EQ(a.timestamp_s(f), b.timestamp_s(f));
  // And once more through a file.
  testing::TempDir dir;
  const std::string path = (dir / "rt.csv").string();
  WriteMarkerCsv(path, b);
  const MarkerTrajectories c = ReadMarkerCsv(path);
  EXPECT_EQ(MaxAbsDifference(a, c), 0.0);
}

TEST(MarkerCsv, RoundTripKeepsPerFrameTimestamps) {
  MarkerTrajectories a = SyntheticMarkers(20, 2, 0.0);
  std::vector<double> times;
  double t = 3.25;
  for (int f = 0; f < 20; ++f) {
    times.push_back(t);
    t += 0.01 + 0.004 * ((f * 7) % 5);  // jittered camera timestamps
  }
  a.SetTimestamps(times);
  ASSERT_EQ(a.rate_hz(), 0.0);
  const MarkerTrajectories b = ParseMarkerCsv(FormatMarkerCsv(a), "rt.csv");
  EXPECT_EQ(MaxAbsDifference(a, b), 0.0);
  EXPECT_EQ(b.rate_hz(), 0.0);
  EXPECT_EQ(b.timestamps_s(), times);
}

TEST(MarkerCsv, TimesPrintedWithSixDecimalsGiveTheUniformRate) {
  std::string csv = "time,A.x,A.y,A.z\n";
  char buffer[64];
  for (int f = 0; f < 1000; ++f) {
    std::snprintf(buffer, sizeof(buffer), "%.6f,1,2,3\n", 0.5 + f / 120.0);
    csv += buffer;
  }
  const MarkerTrajectories m = ParseMarkerCsv(csv, "t.csv");
  EXPECT_EQ(m.rate_hz(), 120.0);
  EXPECT_DOUBLE_EQ(m.timestamp_s(0), 0.5);
  EXPECT_NEAR(m.timestamp_s(999), 0.5 + 999 / 120.0, 1e-12);
}

TEST(MarkerCsv, WriteRejectsNamesCsvCannotHoldAndLeavesNoFile) {
  testing::TempDir dir;
  const std::string path = (dir / "bad.csv").string();
  for (const std::string name : {"a,b", "a\"b", "a\nb", " a", ""}) {
    MarkerTrajectories t({name}, 2, 10.0);
    EXPECT_INPUT_ERROR(WriteMarkerCsv(path, t), "bad.csv");
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(MarkerCsv, SingleFrameUsesGivenRate) {
  const MarkerTrajectories m = ParseMarkerCsv("time,A.x,A.y,A.z\n2,1,2,3\n", "t.csv", 50.0);
  EXPECT_DOUBLE_EQ(m.rate_hz(), 50.0);
  EXPECT_DOUBLE_EQ(m.timestamp_s(0), 2.0);
}

TEST(MarkerCsv, BrokenSyntheticFilesGiveInputErrorOnly) {
  const std::string valid = FormatMarkerCsv(SyntheticMarkers(30, 3, 60.0));
  const std::vector<std::uint8_t> bytes(valid.begin(), valid.end());
  int failures = 0;
  for (const testing::BrokenFile& b :
       testing::MakeBrokenVariants(bytes, 300, testing::TestSeed())) {
    ExpectSucceedsOrInputError(b.label, [&] {
      try {
        ParseMarkerCsv(Bytes(b.bytes), "broken.csv");
      } catch (const InputError&) {
        ++failures;
        throw;
      }
    });
  }
  EXPECT_GT(failures, 0);
}

// ---- VHDC ----

TEST(VhdcCsv, ParsesSyntheticRowsWithDefaultNames) {
  std::string row;
  for (int c = 0; c < 21; ++c) row += (c ? "," : "") + std::to_string(c);
  const MarkerTrajectories m = ParseVhdcCsv(row + "\n" + row + "\n", "h.txt", 240.0);
  EXPECT_EQ(m.names(), DefaultVhdcMarkerNames());
  EXPECT_EQ(m.num_frames(), 2);
  EXPECT_DOUBLE_EQ(m.rate_hz(), 240.0);
  EXPECT_EQ(m.position(1, 6), Eigen::Vector3d(18, 19, 20));
  EXPECT_NE(m.description.find("240 Hz given"), std::string::npos) << m.description;
}

TEST(VhdcCsv, RateIsRequiredAndTheMessageExplains) {
  const std::string row = "1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21\n";
  EXPECT_INPUT_ERROR(ParseVhdcCsv(row, "h.txt", 0.0), "--rate");
  EXPECT_INPUT_ERROR(ParseVhdcCsv(row, "h.txt", 0.0), "120 Hz");
  EXPECT_INPUT_ERROR(ParseVhdcCsv(row, "h.txt", 0.0), "240 Hz");
}

TEST(VhdcCsv, ColumnCountsMustMatchNames) {
  EXPECT_INPUT_ERROR(ParseVhdcCsv("1,2,3,4\n", "h.txt", 120.0), "not a multiple of 3");
  EXPECT_INPUT_ERROR(ParseVhdcCsv("1,2,3,4,5,6\n", "h.txt", 120.0), "line 1: expected 21");
  EXPECT_INPUT_ERROR(ParseVhdcCsv("1,2,3,4,5,6\n", "h.txt", 120.0, {"a", "b", "c"}),
                     "3 names were given");
  const MarkerTrajectories m = ParseVhdcCsv("1,2,3,4,5,6\n,,,7,8,9\n", "h.txt", 120.0, {"a", "b"});
  EXPECT_EQ(m.names(), (std::vector<std::string>{"a", "b"}));
  EXPECT_FALSE(m.valid(1, 0));
  EXPECT_EQ(m.position(1, 1), Eigen::Vector3d(7, 8, 9));
  EXPECT_INPUT_ERROR(ParseVhdcCsv("1,2,3,4,5,6\n", "h.txt", 120.0, {"a", "a"}), "twice");
  EXPECT_INPUT_ERROR(ParseVhdcCsv("1,2,3,4,5,x\n", "h.txt", 120.0, {"a", "b"}), "line 1, column 6");
  EXPECT_INPUT_ERROR(ParseVhdcCsv("", "h.txt", 120.0), "no data");
}

TEST(VhdcCsv, RealHorseFiles) {
  MESHSTEER_REQUIRE_SHARED_DATA(dir, "vhdc-horse-markers");
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("Horse1_", 0) != 0) continue;
    ++files;
    const MarkerTrajectories m = ReadVhdcCsv(entry.path().string(), 120.0);
    SCOPED_TRACE(name);
    EXPECT_EQ(m.num_markers(), 7);
    // M1 sessions hold 600 frames, M2/M3 1200 (one M3 file 1199).
    if (name.find("_M1_") != std::string::npos) {
      EXPECT_EQ(m.num_frames(), 600);
    } else {
      EXPECT_GE(m.num_frames(), 1199);
      EXPECT_LE(m.num_frames(), 1200);
    }
    EXPECT_EQ(m.CountValid(), m.num_frames() * 7);
    for (int f = 0; f < m.num_frames(); f += 50) {
      // z-up, metres: withers about 1.2-1.35 m high, hooves near the ground.
      EXPECT_GT(m.position(f, 1).z(), 1.15);
      EXPECT_LT(m.position(f, 1).z(), 1.40);
      for (int hoof = 3; hoof < 7; ++hoof) {
        EXPECT_GT(m.position(f, hoof).z(), -0.03);
        EXPECT_LT(m.position(f, hoof).z(), 0.25);
      }
      // x forward: head ahead of the withers ahead of the sacrum.
      EXPECT_GT(m.position(f, 0).x(), m.position(f, 1).x());
      EXPECT_GT(m.position(f, 1).x(), m.position(f, 2).x());
    }
  }
  EXPECT_EQ(files, 18);
}

TEST(VhdcCsv, BrokenRealFileGivesInputErrorOnly) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "vhdc-horse-markers/Horse1_M1_walk1_kinematics.txt");
  const std::vector<std::uint8_t> bytes = testing::ReadFileBytes(path);
  for (const testing::BrokenFile& b :
       testing::MakeBrokenVariants(bytes, 200, testing::TestSeed())) {
    ExpectSucceedsOrInputError(b.label, [&] { ParseVhdcCsv(Bytes(b.bytes), "broken.txt", 120.0); });
  }
}

}  // namespace
}  // namespace meshsteer
