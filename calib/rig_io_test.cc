#include "calib/rig_io.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

CameraRig TwoCameraRig() {
  CameraRig rig;
  Camera::Params p;
  p << 900, 901, 640, 360, -0.1, 0.02, 0.001, -0.002, 0.003;
  rig.cameras.push_back({"cam0", Camera(1280, 720, p), Rigid3::Identity()});
  rig.cameras.push_back(
      {"cam1", Camera(1280, 720, p),
       Rigid3(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0).normalized())),
              Eigen::Vector3d(-0.8, 0.05, 0.2))});
  return rig;
}

TEST(RigIo, RoundTrip) {
  testing::TempDir dir;
  const CameraRig rig = TwoCameraRig();
  WriteRig((dir / "rig.yaml").string(), rig);
  const CameraRig back = ReadRig((dir / "rig.yaml").string());
  ASSERT_EQ(back.num_cameras(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(back.cameras[i].name, rig.cameras[i].name);
    EXPECT_LT((back.cameras[i].camera.params() - rig.cameras[i].camera.params()).norm(), 1e-9);
    EXPECT_EQ(back.cameras[i].camera.width_px(), 1280);
    const Eigen::Vector3d x(0.3, -0.2, 3.0);
    EXPECT_LT((back.cameras[i].cam_from_world * x - rig.cameras[i].cam_from_world * x).norm(), 1e-9);
  }
}

TEST(RigIo, ErrorsNameTheField) {
  testing::TempDir dir;
  WriteRig((dir / "rig.yaml").string(), TwoCameraRig());
  std::ifstream in(dir / "rig.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  // Break camera 1's R (replace its 3 x 3 with 2 x 2 data).
  const auto pos = text.rfind("R: !!opencv-matrix");
  ASSERT_NE(pos, std::string::npos);
  std::string broken = text.substr(0, pos) +
                       "R: !!opencv-matrix\n         rows: 2\n         cols: 2\n         dt: d\n         data: [1, 0, 0, 1]\n      " +
                       text.substr(text.find("T: !!opencv-matrix", pos));
  std::ofstream(dir / "broken.yaml") << broken;
  try {
    ReadRig((dir / "broken.yaml").string());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera 1, field 'R'"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "empty.yaml") << "%YAML:1.0\nfoo: 1\n";
  EXPECT_THROW(ReadRig((dir / "empty.yaml").string()), InputError);
  EXPECT_THROW(ReadRig((dir / "missing.yaml").string()), InputError);
  std::ofstream(dir / "garbage.yaml") << "\x01\x02{{{[[[:::\n";
  EXPECT_THROW(ReadRig((dir / "garbage.yaml").string()), InputError);
}

TEST(RigIo, BrokenVariantsThrowInputErrorOnly) {
  testing::TempDir dir;
  WriteRig((dir / "rig.yaml").string(), TwoCameraRig());
  const auto bytes = testing::ReadFileBytes(dir / "rig.yaml");
  int rejected = 0, accepted = 0;
  for (const auto& variant : testing::MakeBrokenVariants(bytes, 200, testing::TestSeed())) {
    testing::WriteFileBytes(dir / "v.yaml", variant.bytes);
    try {
      ReadRig((dir / "v.yaml").string());
      ++accepted;
    } catch (const InputError&) {
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 0);
  std::cout << "broken rig variants: " << rejected << " rejected, " << accepted << " accepted\n";
}

}  // namespace
}  // namespace meshsteer
