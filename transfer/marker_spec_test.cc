#include "transfer/marker_spec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

using ::testing::HasSubstr;

constexpr char kHorse[] = R"(markers:
  withers: 2884
  sacrum: 21
  head: 5229
  hoof_fl: 2092
reference: [sacrum, withers]
limbs:
  - [withers, hoof_fl]
  - [withers, head]
)";

std::string ErrorOf(const std::string& text) {
  try {
    ParseMarkerSpec(text, "spec.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(MarkerSpecTest, ParsesTheIssueExample) {
  const MarkerSpec spec = ParseMarkerSpec(kHorse, "spec.yaml");
  ASSERT_EQ(spec.num_markers(), 4);
  EXPECT_EQ(spec.names[0], "withers");
  EXPECT_EQ(spec.vertices[2], 5229);
  ASSERT_TRUE(spec.reference);
  EXPECT_EQ(spec.reference->first, 1);
  EXPECT_EQ(spec.reference->second, 0);
  ASSERT_EQ(spec.limbs.size(), 2u);
  EXPECT_EQ(spec.limbs[1], (std::vector<int>{0, 2}));
}

TEST(MarkerSpecTest, FormatRoundTrips) {
  const MarkerSpec spec = ParseMarkerSpec(kHorse, "spec.yaml");
  const MarkerSpec again = ParseMarkerSpec(FormatMarkerSpec(spec), "formatted");
  EXPECT_EQ(again.names, spec.names);
  EXPECT_EQ(again.vertices, spec.vertices);
  EXPECT_EQ(again.reference, spec.reference);
  EXPECT_EQ(again.limbs, spec.limbs);
}

TEST(MarkerSpecTest, ReferenceAndLimbsAreOptional) {
  const MarkerSpec spec = ParseMarkerSpec("markers: {a: 1, b: 2}\n", "s");
  EXPECT_FALSE(spec.reference);
  EXPECT_TRUE(spec.limbs.empty());
}

TEST(MarkerSpecTest, BadSpecsGiveClearErrors) {
  EXPECT_THAT(ErrorOf("markers: [1, 2]\n"), HasSubstr("'markers' must be a non-empty map"));
  EXPECT_THAT(ErrorOf("limbs: []\n"), HasSubstr("'markers'"));
  EXPECT_THAT(ErrorOf("markers: {a: -3}\n"), HasSubstr("vertex must be >= 0"));
  EXPECT_THAT(ErrorOf("markers: {a: x1}\n"), HasSubstr("must be an integer"));
  EXPECT_THAT(ErrorOf("markers: {a: 1, b: 2}\nreference: [a, a]\n"), HasSubstr("two distinct"));
  EXPECT_THAT(ErrorOf("markers: {a: 1, b: 2}\nreference: [a, c]\n"), HasSubstr("'c'"));
  EXPECT_THAT(ErrorOf("markers: {a: 1, b: 2}\nlimbs: [[a]]\n"), HasSubstr("at least 2 markers"));
  EXPECT_THAT(ErrorOf("markers: {a: 1, b: 2, c: 3}\nlimbs: [[a, b, a]]\n"),
              HasSubstr("not a simple path"));
  EXPECT_THAT(ErrorOf("markers: {a: 1, b: 2}\nlimbs: [[a, z]]\n"), HasSubstr("'z'"));
  EXPECT_THAT(ErrorOf("markers: {a: 1}\nbogus: 3\n"), HasSubstr("unknown key 'bogus'"));
  EXPECT_THAT(ErrorOf("markers: {a: 1\n"), HasSubstr("spec.yaml"));
}

TEST(MarkerSpecTest, VertexRangeAndMissingMarkers) {
  const MarkerSpec spec = ParseMarkerSpec(kHorse, "spec.yaml");
  EXPECT_NO_THROW(CheckMarkerSpec(spec, 8431, "spec.yaml"));
  try {
    CheckMarkerSpec(spec, 3000, "spec.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("5229 is out of range"));
  }
  MarkerTrajectories markers({"withers", "sacrum", "head"}, 5, 100.0);
  try {
    MatchSpecMarkers(spec, markers, "trot.c3d");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'hoof_fl'"));
    EXPECT_THAT(e.what(), HasSubstr("trot.c3d"));
  }
}

}  // namespace
}  // namespace meshsteer
