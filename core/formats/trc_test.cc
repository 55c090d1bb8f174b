#include "core/formats/trc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/formats/marker_csv.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

// A TRC as OpenSim's examples and Motion Analysis Cortex write it: mm, blank line before the
// data, trailing tabs, CRLF, a missing marker as empty cells.
const char kOpenSimStyle[] =
    "PathFileType\t4\t(X/Y/Z)\tsubject01_walk1.trc\r\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\r\n"
    "60.00\t60.00\t3\t2\tmm\t60.00\t1\t3\r\n"
    "Frame#\tTime\tR.ASIS\t\t\tL.ASIS\t\t\t\r\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\r\n"
    "\r\n"
    "1\t0.000\t1000.5\t-20.25\t930\t1001\t-21\t931\t\r\n"
    "2\t0.017\t1010.5\t-20.00\t931\t\t\t\t\r\n"
    "3\t0.033\t1020.5\t-19.75\t932\t1021\t-20\t933\t\r\n";

TEST(Trc, ReadsTheStandardLayout) {
  TrcInfo info;
  const MarkerTrajectories m = ParseTrc(kOpenSimStyle, "walk.trc", &info);
  ASSERT_EQ(m.num_frames(), 3);
  ASSERT_EQ(m.num_markers(), 2);
  EXPECT_EQ(m.names(), (std::vector<std::string>{"R.ASIS", "L.ASIS"}));
  EXPECT_EQ(m.rate_hz(), 60.0);  // times printed with 3 decimals still give DataRate exactly
  EXPECT_DOUBLE_EQ(m.timestamp_s(2), 2.0 / 60.0);
  EXPECT_NEAR((m.position(0, 0) - Eigen::Vector3d(1.0005, -0.02025, 0.93)).norm(), 0, 1e-15);
  EXPECT_FALSE(m.valid(1, 1));
  EXPECT_TRUE(m.valid(2, 1));
  EXPECT_EQ(info.units, "mm");
  EXPECT_EQ(info.declared_frames, 3);
  EXPECT_EQ(info.declared_markers, 2);
  EXPECT_DOUBLE_EQ(info.data_rate_hz, 60.0);
  EXPECT_DOUBLE_EQ(info.metres_per_unit, 0.001);
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST(Trc, HeaderCountsThatDisagreeWithTheDataAreNotedNotFatal) {
  std::string trc = Replace(kOpenSimStyle, "60.00\t60.00\t3\t2", "60.00\t60.00\t150\t41");
  const MarkerTrajectories m = ParseTrc(trc, "walk.trc");
  EXPECT_EQ(m.num_frames(), 3);
  EXPECT_EQ(m.num_markers(), 2);
  EXPECT_NE(m.description.find("NumFrames 150 but 3 data rows"), std::string::npos)
      << m.description;
  EXPECT_NE(m.description.find("NumMarkers 41"), std::string::npos) << m.description;
}

TEST(Trc, UnitsAreConvertedToMetres) {
  for (const auto& [units, scale] :
       std::vector<std::pair<std::string, double>>{{"m", 1.0}, {"cm", 0.01}, {"MM", 0.001}}) {
    const MarkerTrajectories m =
        ParseTrc(Replace(kOpenSimStyle, "\tmm\t", "\t" + units + "\t"), "u.trc");
    EXPECT_NEAR(m.position(0, 0).x(), 1000.5 * scale, 1e-12) << units;
  }
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "\tmm\t", "\tfurlong\t"), "u.trc"),
                     "u.trc: line 3: Units: expected mm, cm or m, found 'furlong'");
}

TEST(Trc, TimeColumnThatDisagreesWithDataRateWins) {
  const std::string trc = Replace(Replace(kOpenSimStyle, "0.017", "0.1"), "0.033", "0.3");
  const MarkerTrajectories m = ParseTrc(trc, "t.trc");
  EXPECT_EQ(m.rate_hz(), 0.0);
  EXPECT_EQ(m.timestamps_s(), (std::vector<double>{0.0, 0.1, 0.3}));
  EXPECT_NE(m.description.find("does not match the declared rate"), std::string::npos);
}

TEST(Trc, SpaceSeparatedRowsAndNoBlankLine) {
  const std::string trc =
      "PathFileType 4 (X/Y/Z) a.trc\n"
      "DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame "
      "OrigNumFrames\n"
      "100 100 2 1 m 100 1 2\n"
      "Frame#\tTime\tA\n"
      "\t\tX1\tY1\tZ1\n"
      "1 0 1 2 3\n"
      "2 0.01 4 5 6\n";
  const MarkerTrajectories m = ParseTrc(trc, "a.trc");
  EXPECT_EQ(m.num_frames(), 2);
  EXPECT_EQ(m.position(1, 0), Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(m.rate_hz(), 100.0);
}

TEST(Trc, MalformedInputNamesTheLine) {
  EXPECT_INPUT_ERROR(ParseTrc("hello\n", "x.trc"), "x.trc: line 1: not a TRC file");
  EXPECT_INPUT_ERROR(ParseTrc("", "x.trc"), "file ends early");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "\tUnits", "\tUnitz"), "x.trc"),
                     "line 2: header lacks Units");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "60.00\t60.00", "sixty\t60.00"), "x.trc"),
                     "line 3: DataRate: expected a number, found 'sixty'");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "Frame#", "Frame"), "x.trc"), "line 4");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "\tZ2\t", "\t"), "x.trc"),
                     "line 5: expected 6 coordinate labels");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "\tY1\t", "\tQ1\t"), "x.trc"),
                     "expected Y1, found 'Q1'");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "\t931\t\t\t\t", "\r"), "x.trc"),
                     "line 8: expected 8 cells");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "-19.75", "-19.7.5"), "x.trc"),
                     "line 9, column 4: expected a number, found '-19.7.5'");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "-19.75", "inf"), "x.trc"), "infinite");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "0.033", "0.010"), "x.trc"),
                     "line 9, column 2: times must increase");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "933\t", "933\t77"), "x.trc"),
                     "extra cell '77'");
  EXPECT_INPUT_ERROR(ParseTrc(Replace(kOpenSimStyle, "3\t0.033", "x\t0.033"), "x.trc"),
                     "Frame#: expected a number");
}

TEST(Trc, DuplicateNamesAreRenamed) {
  const MarkerTrajectories m = ParseTrc(Replace(kOpenSimStyle, "L.ASIS", "R.ASIS"), "d.trc");
  EXPECT_EQ(m.names(), (std::vector<std::string>{"R.ASIS", "R.ASIS#2"}));
  EXPECT_NE(m.description.find("renamed"), std::string::npos);
}

MarkerTrajectories Synthetic(int frames, double rate_hz) {
  MarkerTrajectories t({"LFHD", "Actor:RFHD", "with space"}, frames, rate_hz);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < 3; ++m) {
      if ((f * 3 + m) % 5 == 1) continue;
      t.Set(f, m, Eigen::Vector3d(0.001 * f + m, std::cos(0.3 * f) * 1.7, -0.123456789 * m));
    }
  }
  return t;
}

// Largest coordinate difference relative to max(1, |value|); +inf if names or masks differ.
double MaxRelDifference(const MarkerTrajectories& a, const MarkerTrajectories& b) {
  if (MaxAbsDifference(a, b) == std::numeric_limits<double>::infinity()) {
    return std::numeric_limits<double>::infinity();
  }
  double d = 0;
  for (int f = 0; f < a.num_frames(); ++f) {
    for (int m = 0; m < a.num_markers(); ++m) {
      if (!a.valid(f, m)) continue;
      for (int k = 0; k < 3; ++k) {
        const double x = a.position(f, m)[k];
        d = std::max(d, std::abs(x - b.position(f, m)[k]) / std::max(1.0, std::abs(x)));
      }
    }
  }
  return d;
}

TEST(Trc, RoundTripInMillimetresAndMetres) {
  const MarkerTrajectories a = Synthetic(40, 250.0);
  for (TrcUnits units : {TrcUnits::kMillimetres, TrcUnits::kMetres}) {
    TrcWriteOptions options;
    options.units = units;
    const MarkerTrajectories b = ParseTrc(FormatTrc(a, "rt.trc", options), "rt.trc");
    EXPECT_LE(MaxRelDifference(a, b), 1e-15);
    if (units == TrcUnits::kMetres) {
      EXPECT_EQ(MaxAbsDifference(a, b), 0.0);
    }
    EXPECT_EQ(b.rate_hz(), 250.0);
    EXPECT_EQ(a.CountValid(), b.CountValid());
  }
  testing::TempDir dir;
  const std::string path = (dir / "rt.trc").string();
  WriteTrc(path, a);
  EXPECT_LE(MaxRelDifference(a, ReadTrc(path)), 1e-15);
}

TEST(Trc, RoundTripKeepsPerFrameTimestamps) {
  MarkerTrajectories a = Synthetic(6, 0.0);
  const std::vector<double> times = {0.0, 0.01, 0.025, 0.03, 0.05, 0.051};
  a.SetTimestamps(times);
  const MarkerTrajectories b = ParseTrc(FormatTrc(a, "t.trc"), "t.trc");
  EXPECT_EQ(b.timestamps_s(), times);
  EXPECT_LE(MaxRelDifference(a, b), 1e-15);
}

TEST(Trc, CsvAndTrcRoundTripEachOther) {
  const MarkerTrajectories a = Synthetic(25, 100.0);
  const MarkerTrajectories via_trc =
      ParseMarkerCsv(FormatMarkerCsv(ParseTrc(FormatTrc(a, "a.trc"), "a.trc")), "a.csv");
  EXPECT_LE(MaxRelDifference(a, via_trc), 1e-15);
  EXPECT_EQ(via_trc.rate_hz(), 100.0);
  const MarkerTrajectories via_csv =
      ParseTrc(FormatTrc(ParseMarkerCsv(FormatMarkerCsv(a), "a.csv"), "a.trc", {TrcUnits::kMetres}),
               "a.trc");
  EXPECT_EQ(MaxAbsDifference(a, via_csv), 0.0);
  for (int f = 0; f < a.num_frames(); ++f) {
    EXPECT_DOUBLE_EQ(a.timestamp_s(f), via_trc.timestamp_s(f));
    EXPECT_DOUBLE_EQ(a.timestamp_s(f), via_csv.timestamp_s(f));
  }
}

// Tokens the way OpenSim's FileAdapter::tokenize splits a line: every delimiter ends a token,
// a final piece only if non-empty.
std::vector<std::string> OpenSimTokens(const std::string& line) {
  std::vector<std::string> tokens;
  std::size_t start = 0;
  std::size_t d;
  while ((d = line.find_first_of("\t\r", start)) != std::string::npos) {
    tokens.push_back(line.substr(start, d - start));
    start = d + 1;
  }
  if (start < line.size()) tokens.push_back(line.substr(start));
  return tokens;
}

TEST(Trc, WrittenLayoutIsWhatOpenSimReads) {
  const MarkerTrajectories a = Synthetic(5, 60.0);
  std::istringstream in(FormatTrc(a, "/some/folder/walk.trc"));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 6u + 5u);
  EXPECT_EQ(lines[0], "PathFileType\t4\t(X/Y/Z)\twalk.trc");
  EXPECT_EQ(lines[1],
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
            "OrigDataStartFrame\tOrigNumFrames");
  EXPECT_EQ(lines[2], "60\t60\t5\t3\tmm\t60\t1\t5");
  EXPECT_EQ(lines[3], "Frame#\tTime\tLFHD\t\t\tActor:RFHD\t\t\twith space\t\t\t");
  EXPECT_EQ(lines[4], "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\t");
  EXPECT_EQ(lines[5], "");
  for (std::size_t i = 6; i < lines.size(); ++i) {
    EXPECT_EQ(OpenSimTokens(lines[i]).size(), 2u + 9u) << lines[i];  // also with missing last
  }
}

TEST(Trc, WriteRejectsWhatTrcCannotHold) {
  testing::TempDir dir;
  const std::string path = (dir / "bad.trc").string();
  MarkerTrajectories tab({"a\tb"}, 2, 10.0);
  EXPECT_INPUT_ERROR(WriteTrc(path, tab), "tab");
  MarkerTrajectories huge({"a"}, 1, 10.0);
  huge.Set(0, 0, Eigen::Vector3d(1e306, 0, 0));
  EXPECT_INPUT_ERROR(WriteTrc(path, huge), "too large");
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
  TrcWriteOptions metres;
  metres.units = TrcUnits::kMetres;
  WriteTrc(path, huge, metres);  // fits in metres
  EXPECT_EQ(ReadTrc(path).position(0, 0).x(), 1e306);
}

TEST(Trc, BrokenFilesGiveInputErrorOnly) {
  const std::string valid = FormatTrc(Synthetic(30, 120.0), "b.trc");
  int failures = 0;
  for (const std::string& base : {valid, std::string(kOpenSimStyle)}) {
    const std::vector<std::uint8_t> bytes(base.begin(), base.end());
    for (const testing::BrokenFile& b :
         testing::MakeBrokenVariants(bytes, 300, testing::TestSeed())) {
      try {
        ParseTrc(std::string(b.bytes.begin(), b.bytes.end()), "broken.trc");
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
