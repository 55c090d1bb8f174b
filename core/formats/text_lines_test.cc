#include "core/formats/text_lines.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"

namespace meshsteer::text {
namespace {

TEST(TextLines, LineReaderHandlesBomCrlfAndMissingFinalBreak) {
  LineReader r(
      "\xEF\xBB\xBF"
      "a\r\nb\n\nc");
  std::string_view line;
  std::vector<std::string> lines;
  while (r.Next(&line)) lines.emplace_back(line);
  EXPECT_EQ(lines, (std::vector<std::string>{"a", "b", "", "c"}));
  EXPECT_EQ(r.line_number(), 4u);
  LineReader empty("");
  EXPECT_FALSE(empty.Next(&line));
}

TEST(TextLines, ParseCellIsStrict) {
  double v = 0;
  EXPECT_EQ(ParseCell(" 1.5 ", &v), CellKind::kNumber);
  EXPECT_EQ(v, 1.5);
  EXPECT_EQ(ParseCell("+2e3", &v), CellKind::kNumber);
  EXPECT_EQ(v, 2000);
  EXPECT_EQ(ParseCell("-.25", &v), CellKind::kNumber);
  EXPECT_EQ(v, -0.25);
  EXPECT_EQ(ParseCell("5.", &v), CellKind::kNumber);
  EXPECT_EQ(ParseCell("", &v), CellKind::kMissing);
  EXPECT_EQ(ParseCell("  ", &v), CellKind::kMissing);
  EXPECT_EQ(ParseCell("NaN", &v), CellKind::kMissing);
  EXPECT_EQ(ParseCell("-nan", &v), CellKind::kMissing);
  EXPECT_EQ(ParseCell("inf", &v), CellKind::kInfinite);
  EXPECT_EQ(ParseCell("-Infinity", &v), CellKind::kInfinite);
  for (const char* bad : {"1.5x", "x", "1,5", "--1", "+-1", "++1", "+", "-", ".", "e5", "1e",
                          "0x10", "nan(1)", "1e400", "1 2", "infinit"}) {
    EXPECT_EQ(ParseCell(bad, &v), CellKind::kInvalid) << bad;
  }
  std::int64_t i = 0;
  EXPECT_TRUE(ParseInt(" 42 ", &i));
  EXPECT_EQ(i, 42);
  EXPECT_TRUE(ParseInt("+7", &i));
  EXPECT_FALSE(ParseInt("4.2", &i));
  EXPECT_FALSE(ParseInt("99999999999999999999", &i));
  EXPECT_FALSE(ParseInt("", &i));
}

TEST(TextLines, SplitKeepsEmptyCells) {
  EXPECT_EQ(Split("a,,b,", ',').size(), 4u);
  EXPECT_EQ(Split("", ',').size(), 1u);
  EXPECT_EQ(SplitWhitespace("  a \t b  ").size(), 2u);
  EXPECT_TRUE(SplitWhitespace(" \t ").empty());
}

TEST(TextLines, FormatDoubleRoundTrips) {
  for (double v : {0.1, 1.0 / 3.0, -1e-300, 12345.678901234567, 0.0, -0.0,
                   std::numeric_limits<double>::max()}) {
    double back = 0;
    ASSERT_EQ(ParseCell(FormatDouble(v), &back), CellKind::kNumber) << FormatDouble(v);
    EXPECT_EQ(back, v);
  }
  EXPECT_EQ(FormatDouble(120.0), "120");
  EXPECT_EQ(Quote(std::string("a\x01\xff", 3)), "'a\\x01\\xff'");
}

TEST(TextLines, CountDecimals) {
  EXPECT_EQ(CountDecimals("0.017"), 3);
  EXPECT_EQ(CountDecimals("12"), 0);
  EXPECT_EQ(CountDecimals("1.5e-3"), 4);
  EXPECT_EQ(CountDecimals("1e5"), 0);
  EXPECT_EQ(CountDecimals("0.008333333333333333"), 18);
}

TEST(TextLines, ApplyTimeColumn) {
  // Printed with 3 decimals at 250 Hz: rounding up to 0.5 ms, still 250 Hz exactly.
  std::vector<double> times;
  int decimals = 0;
  char buffer[32];
  for (int f = 0; f < 100; ++f) {
    std::snprintf(buffer, sizeof(buffer), "%.3f", f / 250.0);
    double t = 0;
    ASSERT_TRUE(ParseDouble(buffer, &t));
    times.push_back(t);
    decimals = std::max(decimals, CountDecimals(buffer));
  }
  MarkerTrajectories m({"a"}, 100, 0.0);
  EXPECT_EQ(ApplyTimeColumn(times, decimals, 250.0, &m), "");
  EXPECT_EQ(m.rate_hz(), 250.0);
  // Without a declared rate the mean interval is snapped to 250 Hz.
  MarkerTrajectories n({"a"}, 100, 0.0);
  ApplyTimeColumn(times, decimals, 0.0, &n);
  EXPECT_EQ(n.rate_hz(), 250.0);
  // Full-precision stamps that are not uniform stay as they are.
  const std::vector<double> jitter = {0.0, 0.0101, 0.0199, 0.0302};
  MarkerTrajectories j({"a"}, 4, 0.0);
  EXPECT_NE(ApplyTimeColumn(jitter, 4, 100.0, &j).find("does not match"), std::string::npos);
  EXPECT_EQ(j.rate_hz(), 0.0);
  EXPECT_EQ(j.timestamps_s(), jitter);
}

TEST(TextLines, MakeNamesUnique) {
  std::vector<std::string> names = {"a", "b", "a", "a#2", "a"};
  EXPECT_NE(MakeNamesUnique(&names), "");
  EXPECT_EQ(names, (std::vector<std::string>{"a", "b", "a#3", "a#2", "a#4"}));
  std::vector<std::string> unique = {"x", "y"};
  EXPECT_EQ(MakeNamesUnique(&unique), "");
}

TEST(TextLines, MarkerBudget) {
  EXPECT_NO_THROW(CheckMarkerBudget(1000, 1000, "f"));
  EXPECT_THROW(CheckMarkerBudget(kMaxMarkerValues, 2, "f"), InputError);
  EXPECT_EQ(SnapRateHz(1.0 / 0.0083333), 120.0);
  EXPECT_EQ(SnapRateHz(29.97), 29.97);
}

}  // namespace
}  // namespace meshsteer::text
