#include "core/formats/asf_amc.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/formats/c3d.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

// Root -> a (along x, length 2, dof rx ry rz) -> b (along z, length 1, local axes turned 90 deg
// about z, dof rx). ":units length 0.0254" makes one unit one metre.
const char kAsf[] =
    "# test skeleton\n"
    ":version 1.10\n"
    ":name test\n"
    ":units\n"
    "  mass 1.0\n"
    "  length 0.0254\n"
    "  angle deg\n"
    ":documentation\n"
    "  hand-made\n"
    ":root\n"
    "  order TX TY TZ RX RY RZ\n"
    "  axis XYZ\n"
    "  position 0 0 0\n"
    "  orientation 0 0 0\n"
    ":bonedata\n"
    "  begin\n"
    "    id 1\n"
    "    name a\n"
    "    direction 1 0 0\n"
    "    length 2\n"
    "    axis 0 0 0 XYZ\n"
    "    dof rx ry rz\n"
    "    limits (-180 180)\n"
    "           (-180 180)\n"
    "           (-180 180)\n"
    "  end\n"
    "  begin\n"
    "    id 2\n"
    "    name b\n"
    "    direction 0 0 1\n"
    "    length 1\n"
    "    axis 0 0 90 XYZ\n"
    "    dof rx\n"
    "    limits (-180 180)\n"
    "  end\n"
    ":hierarchy\n"
    "  begin\n"
    "    root a\n"
    "    a b\n"
    "  end\n";

const char kAmc[] =
    ":FULLY-SPECIFIED\n"
    ":DEGREES\n"
    "1\n"
    "root 1 2 3 0 0 0\n"
    "a 0 0 0\n"
    "b 0\n"
    "2\n"
    "root 0 0 0 0 0 90\n"
    "a 0 0 0\n"
    "b 0\n"
    "3\n"
    "root 0 0 0 0 0 0\n"
    "a 0 0 0\n"
    "b 90\n"
    "4\n"
    "root 0 0 0 90 0 90\n"
    "a 0 0 0\n"
    "b 0\n";

void ExpectNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  EXPECT_LT((a - b).norm(), 1e-12) << a.transpose() << " vs " << b.transpose();
}

AmcReadOptions At120() {
  AmcReadOptions o;
  o.rate_hz = 120;
  return o;
}

TEST(AsfAmc, ForwardKinematicsMatchesHandComputedPositions) {
  const MarkerTrajectories m = ParseAsfAmc(kAsf, "t.asf", kAmc, "t.amc", At120());
  EXPECT_EQ(m.names(), (std::vector<std::string>{"root", "a", "b"}));
  ASSERT_EQ(m.num_frames(), 4);
  EXPECT_EQ(m.rate_hz(), 120.0);
  // Frame 1: translation only.
  ExpectNear(m.position(0, 0), {1, 2, 3});
  ExpectNear(m.position(0, 1), {3, 2, 3});
  ExpectNear(m.position(0, 2), {3, 2, 4});
  // Frame 2: root Rz(90): x -> y.
  ExpectNear(m.position(1, 1), {0, 2, 0});
  ExpectNear(m.position(1, 2), {0, 2, 1});
  // Frame 3: b turns 90 deg about its local x, which C maps to world y: z -> x.
  // (Without C it would turn about world x: z -> -y.)
  ExpectNear(m.position(2, 2), {3, 0, 0});
  // Frame 4: root RX 90 then RZ 90 about fixed axes: R = Rz * Rx.
  ExpectNear(m.position(3, 1), {0, 2, 0});
  ExpectNear(m.position(3, 2), {1, 2, 0});
}

TEST(AsfAmc, RadiansScaleAndMissingRate) {
  std::string amc = kAmc;
  amc.replace(amc.find(":DEGREES"), 8, ":RADIANS");
  amc.replace(amc.find("b 90"), 4, "b 1.5707963267948966");
  AmcReadOptions o = At120();
  o.scale_m = 0.5;
  const MarkerTrajectories m = ParseAsfAmc(kAsf, "t.asf", amc, "t.amc", o);
  ExpectNear(m.position(2, 2), {1.5, 0, 0});
  EXPECT_INPUT_ERROR(ParseAsfAmc(kAsf, "t.asf", kAmc, "t.amc", {}), "120 Hz");
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST(AsfAmc, MalformedInputNamesFileAndLine) {
  const auto parse = [](const std::string& asf, const std::string& amc) {
    return ParseAsfAmc(asf, "t.asf", amc, "t.amc", At120());
  };
  EXPECT_INPUT_ERROR(parse(kAsf, Replace(kAmc, "b 90", "b")), "t.amc: line 14: 'b': expected 1");
  EXPECT_INPUT_ERROR(parse(kAsf, Replace(kAmc, "b 90", "b x")), "line 14: 'b': expected a finite");
  EXPECT_INPUT_ERROR(parse(kAsf, Replace(kAmc, "b 90", "c 90")), "'c' is not in the skeleton");
  EXPECT_INPUT_ERROR(parse(kAsf, Replace(kAmc, "b 90", "a 90 0 0")), "appears twice");
  EXPECT_INPUT_ERROR(parse(kAsf, Replace(kAmc, "\n3\n", "\n5\n")), "expected consecutive");
  EXPECT_INPUT_ERROR(parse(kAsf, std::string(kAmc) + "5\nroot 0 0 0 0 0 0\n"),
                     "line 19: frame 5 has no values for 'a'");
  EXPECT_INPUT_ERROR(parse(kAsf, ":DEGREES\nroot 0 0 0 0 0 0\n"), "expected a frame number");
  EXPECT_INPUT_ERROR(parse(kAsf, ""), "no frames");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "dof rx\n", "dof tx\n"), kAmc),
                     "t.asf: line 33: dof 'tx' is not supported");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "    a b\n", ""), kAmc), "'b' is not in the :hierarchy");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "    a b\n", "    a b\n    b a\n"), kAmc), "two parents");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "    root a\n", "    b a\n"), kAmc), "cycle");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "name b", "name a"), kAmc), "defined twice");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "length 2\n", "length two\n"), kAmc),
                     "line 20: length: expected a number");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "direction 1 0 0", "direction 1 0"), kAmc),
                     "direction: expected 3 numbers");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "axis 0 0 90 XYZ", "axis 0 0 90 XYQ"), kAmc), "axis");
  EXPECT_INPUT_ERROR(parse(Replace(kAsf, "  end\n  begin", "  begin"), kAmc), "'begin' inside");
  EXPECT_INPUT_ERROR(parse("", kAmc), "no :bonedata");
  EXPECT_INPUT_ERROR(parse("hello\n", kAmc), "line 1: expected an ASF section");
}

TEST(AsfAmc, FindsTheSkeletonBesideTheMotion) {
  testing::TempDir dir;
  testing::WriteFileBytes(dir / "HDM_dg.asf", {});
  testing::WriteFileBytes(dir / "HDM.asf", {});
  testing::WriteFileBytes(dir / "HDM_mm.asf", {});
  EXPECT_EQ(FindAsfForAmc((dir / "HDM_dg_06-03_03_120.amc").string()),
            (dir / "HDM_dg.asf").string());
  EXPECT_INPUT_ERROR(FindAsfForAmc((dir / "other.amc").string()), "no .asf skeleton");
}

TEST(AsfAmc, Hdm05AgainstItsC3dMarkers) {
  MESHSTEER_REQUIRE_SHARED_DATA(amc, "hdm05-mocap/HDM_dg_06-03_03_120.amc");
  MESHSTEER_REQUIRE_SHARED_DATA(c3d, "hdm05-mocap/HDM_dg_06-03_03_120.c3d");
  const MarkerTrajectories m = ReadAmc(amc.string(), "", At120());
  std::cout << m.description << "\n";
  EXPECT_EQ(m.num_markers(), 31);  // root + 30 bones
  EXPECT_EQ(m.CountValid(), m.num_markers() * m.num_frames());
  const MarkerTrajectories markers = ReadC3d(c3d.string());
  std::cout << "AMC frames " << m.num_frames() << ", C3D frames " << markers.num_frames() << "\n";
  // Same take, same skeleton size: compare rotation-free figures (the axes may differ).
  // Head top above the lower toe, AMC (y-up) vs. C3D head/toe markers (vertical = the axis with
  // the largest head-minus-toe difference).
  const int head = *m.FindMarker("head");
  const int ltoes = *m.FindMarker("ltoes");
  const int rtoes = *m.FindMarker("rtoes");
  // Labels are "<subject>:<Plug-in-Gait name>" ("Daniel:LFHD").
  const auto find = [&](const std::string& suffix) -> std::optional<int> {
    for (int i = 0; i < markers.num_markers(); ++i) {
      const std::string& n = markers.name(i);
      if (n.size() >= suffix.size() &&
          n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0) {
        return i;
      }
    }
    return std::nullopt;
  };
  const auto lfhd = find(":LFHD");
  const auto ltoe = find(":LTOE");
  const auto rtoe = find(":RTOE");
  ASSERT_TRUE(lfhd && ltoe && rtoe);
  const double amc_height =
      m.position(0, head).y() - std::min(m.position(0, ltoes).y(), m.position(0, rtoes).y());
  const Eigen::Vector3d d = markers.position(0, *lfhd) - markers.position(0, *ltoe);
  int up = 0;
  d.cwiseAbs().maxCoeff(&up);
  const double c3d_height =
      markers.position(0, *lfhd)[up] -
      std::min(markers.position(0, *ltoe)[up], markers.position(0, *rtoe)[up]);
  // Path length of the root vs. of the mean of the four pelvis markers.
  const char* pelvis[] = {":LFWT", ":RFWT", ":LBWT", ":RBWT"};
  std::vector<int> pelvis_index;
  for (const char* p : pelvis) {
    const auto i = find(p);
    ASSERT_TRUE(i.has_value()) << p;
    pelvis_index.push_back(*i);
  }
  const int frames = std::min(m.num_frames(), markers.num_frames());
  double amc_path = 0, c3d_path = 0;
  Eigen::Vector3d previous_pelvis = Eigen::Vector3d::Zero();
  for (int f = 0; f < frames; ++f) {
    Eigen::Vector3d pelvis_centre = Eigen::Vector3d::Zero();
    for (int i : pelvis_index) pelvis_centre += markers.position(f, i) / 4.0;
    if (f > 0) {
      amc_path += (m.position(f, 0) - m.position(f - 1, 0)).norm();
      c3d_path += (pelvis_centre - previous_pelvis).norm();
    }
    previous_pelvis = pelvis_centre;
  }
  std::cout << "frame 1: head-over-lower-toe AMC " << amc_height << " m, C3D LFHD-over-toe "
            << c3d_height << " m (axis " << up << "); root path " << amc_path
            << " m vs pelvis-marker path " << c3d_path << " m over " << frames << " frames\n";
  // Joint positions against the skin markers nearest them, after one rigid alignment over all
  // frames: a wrong rotation convention puts bent knees and elbows decimetres off.
  const std::vector<std::pair<const char*, const char*>> pairs = {
      {"lfemur", ":LKNE"},   {"rfemur", ":RKNE"},   {"ltibia", ":LANK"},  {"rtibia", ":RANK"},
      {"lhumerus", ":LELB"}, {"rhumerus", ":RELB"}, {"lradius", ":LWRA"}, {"rradius", ":RWRA"},
      {"head", ":LFHD"},     {"lfoot", ":LTOE"},    {"rfoot", ":RTOE"}};
  Eigen::Matrix3Xd from(3, frames * static_cast<int>(pairs.size()));
  Eigen::Matrix3Xd to(3, from.cols());
  int col = 0;
  for (int f = 0; f < frames; ++f) {
    for (const auto& [joint, marker] : pairs) {
      const auto j = m.FindMarker(joint);
      const auto k = find(marker);
      ASSERT_TRUE(j && k) << joint << " " << marker;
      from.col(col) = m.position(f, *j);
      to.col(col) = markers.position(f, *k);
      ++col;
    }
  }
  const Eigen::Matrix4d t = Eigen::umeyama(from, to, /*with_scaling=*/false);
  const Eigen::Matrix3Xd aligned =
      (t.topLeftCorner<3, 3>() * from).colwise() + t.topRightCorner<3, 1>();
  const double rms = std::sqrt((aligned - to).colwise().squaredNorm().mean());
  double worst = 0;
  for (int c = 0; c < to.cols(); ++c) worst = std::max(worst, (aligned.col(c) - to.col(c)).norm());
  // A joint centre sits at a fixed distance from a marker on the same bone: the spread of that
  // distance (in the aligned frame) over the take tests the rotations.
  double worst_spread = 0;
  for (std::size_t q = 0; q < pairs.size(); ++q) {
    std::vector<double> dist;
    for (int f = 0; f < frames; ++f) {
      const int c = f * static_cast<int>(pairs.size()) + static_cast<int>(q);
      dist.push_back((aligned.col(c) - to.col(c)).norm());
    }
    double mean = 0, var = 0;
    for (double x : dist) mean += x / dist.size();
    for (double x : dist) var += (x - mean) * (x - mean) / dist.size();
    std::cout << pairs[q].first << "-" << pairs[q].second << " " << mean << " +- " << std::sqrt(var)
              << "\n";
    worst_spread = std::max(worst_spread, std::sqrt(var));
  }
  EXPECT_LT(worst_spread, 0.04);  // measured 0.027; intrinsic order instead: 0.074
  std::cout << "joints vs nearest markers after rigid alignment: RMS " << rms << " m, max " << worst
            << " m\n";
  EXPECT_LT(rms, 0.10);  // measured 0.077 (skin markers vs joint centres); intrinsic: 0.19
  EXPECT_GT(amc_height, 1.3);
  EXPECT_LT(amc_height, 2.0);
  EXPECT_NEAR(amc_height, c3d_height, 0.15);
  EXPECT_NEAR(amc_path, c3d_path, 0.1 * c3d_path + 0.05);
}

TEST(AsfAmc, BrokenFilesGiveInputErrorOnly) {
  int failures = 0;
  auto run = [&](const std::string& asf, const std::string& amc, const std::string& label) {
    try {
      ParseAsfAmc(asf, "broken.asf", amc, "broken.amc", At120());
    } catch (const InputError&) {
      ++failures;
    } catch (const std::exception& e) {
      ADD_FAILURE() << label << ": unexpected exception " << e.what();
    }
  };
  std::string real_asf = kAsf, real_amc = kAmc;
  const auto asf_path = testing::SharedDataPath("hdm05-mocap/HDM_dg.asf");
  const auto amc_path = testing::SharedDataPath("hdm05-mocap/HDM_dg_06-03_03_120.amc");
  if (!asf_path.empty() && !amc_path.empty()) {
    const auto a = testing::ReadFileBytes(asf_path);
    const auto b = testing::ReadFileBytes(amc_path);
    real_asf.assign(a.begin(), a.end());
    real_amc.assign(b.begin(), b.begin() + std::min<std::size_t>(b.size(), 8000));
    // The real file has CRLF line ends.
    const std::string one_frame = real_amc.substr(0, real_amc.find("\n2\r\n") + 1);
    EXPECT_EQ(ParseAsfAmc(real_asf, "a", one_frame, "b", At120()).num_frames(), 1);
  }
  for (const auto& [asf, amc] :
       std::vector<std::pair<std::string, std::string>>{{kAsf, kAmc}, {real_asf, real_amc}}) {
    const std::vector<std::uint8_t> asf_bytes(asf.begin(), asf.end());
    const std::vector<std::uint8_t> amc_bytes(amc.begin(), amc.end());
    for (const auto& b : testing::MakeBrokenVariants(asf_bytes, 200, testing::TestSeed())) {
      run(std::string(b.bytes.begin(), b.bytes.end()), amc, "asf " + b.label);
    }
    for (const auto& b : testing::MakeBrokenVariants(amc_bytes, 200, testing::TestSeed())) {
      run(asf, std::string(b.bytes.begin(), b.bytes.end()), "amc " + b.label);
    }
  }
  EXPECT_GT(failures, 0);
}

}  // namespace
}  // namespace meshsteer
