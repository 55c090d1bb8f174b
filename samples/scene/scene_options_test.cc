// Presets, scene files (YAML and JSON) and their errors, and the rig they make.
#include "samples/scene/scene_options.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "core/error.h"
#include "samples/scene/scene_writer.h"
#include "tests/testing/testing.h"

namespace meshsteer::scene {
namespace {

// The InputError message of parsing `text`, or "" if it parsed.
std::string ErrorOf(const std::string& text, bool json = false) {
  try {
    ParseSceneText(text, "bad.yaml", json);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SceneOptionsTest, PresetsExistAndAreValid) {
  const std::vector<std::string> names = ListPresets();
  for (const char* required :
       {"horse-gallop-mesh", "horse-trot-3cam", "horse-trot-3cam-colour", "biped-walk-4cam",
        "calib-aprilgrid-3cam", "calib-charuco-3cam"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
  }
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    const SceneOptions o = PresetOptions(name);
    EXPECT_EQ(o.name, name);
    EXPECT_FALSE(PresetDescription(name).empty());
    EXPECT_NO_THROW(o.Check());
    if (o.has_cameras()) {
      const CameraRig rig = MakeSceneRig(o, EstimateCaptureVolume(o));
      EXPECT_GE(rig.num_cameras(), 2);
      EXPECT_LE(rig.num_cameras(), 8);
    }
  }
  const SceneOptions trot = PresetOptions("horse-trot-3cam");
  EXPECT_EQ(trot.frames, 300);
  EXPECT_EQ(trot.fps, 30.0);
  EXPECT_EQ(trot.cameras.count, 3);
  EXPECT_THROW(PresetOptions("no-such-preset"), InputError);
}

TEST(SceneOptionsTest, CalibrationPresetsShareTheHorseRig) {
  const SceneOptions trot = PresetOptions("horse-trot-3cam");
  const CameraRig a = MakeSceneRig(trot, EstimateCaptureVolume(trot));
  for (const char* name : {"calib-aprilgrid-3cam", "calib-charuco-3cam", "calib-chessboard-3cam",
                           "horse-trot-3cam-colour"}) {
    SCOPED_TRACE(name);
    const SceneOptions o = PresetOptions(name);
    const CameraRig b = MakeSceneRig(o, EstimateCaptureVolume(o));
    ASSERT_EQ(a.num_cameras(), b.num_cameras());
    for (int c = 0; c < a.num_cameras(); ++c) {
      EXPECT_EQ(a.cameras[c].camera.params(), b.cameras[c].camera.params());
      EXPECT_EQ(a.cameras[c].cam_from_world.ToMatrix(), b.cameras[c].cam_from_world.ToMatrix());
    }
  }
}

TEST(SceneOptionsTest, RigIsWebcamLikeAndSeeded) {
  SceneOptions o = PresetOptions("horse-trot-3cam");
  const CameraRig a = MakeSceneRig(o, EstimateCaptureVolume(o));
  for (const RigCamera& c : a.cameras) {
    EXPECT_EQ(c.camera.width_px(), 1280);
    EXPECT_EQ(c.camera.height_px(), 720);
    EXPECT_NEAR(c.camera.fx(), 900.0, 90.0);
    EXPECT_NEAR(c.camera.params()[4], -0.1, 0.05);  // k1
    EXPECT_TRUE(c.camera.Validate().empty());
    // Looks at the volume centre: it projects near the image centre.
    const auto uv = c.camera.Project(c.cam_from_world * Eigen::Vector3d(0, 0.9, 0));
    ASSERT_TRUE(uv.has_value());
    EXPECT_NEAR(uv->x(), 640, 100);
    EXPECT_NEAR(uv->y(), 360, 100);
  }
  o.seed = 2;
  const CameraRig b = MakeSceneRig(o, EstimateCaptureVolume(o));
  EXPECT_NE(a.cameras[0].camera.params(), b.cameras[0].camera.params());
}

TEST(SceneOptionsTest, YamlRoundTripOfEveryPreset) {
  for (const std::string& name : ListPresets()) {
    SCOPED_TRACE(name);
    const SceneOptions o = PresetOptions(name);
    const std::string text = FormatSceneYaml(o);
    const SceneOptions back = ParseSceneText(text, name + ".yaml", false);
    EXPECT_EQ(FormatSceneYaml(back), text);
  }
}

TEST(SceneOptionsTest, PresetPlusOverridesInYamlAndJson) {
  const SceneOptions y = ParseSceneText(
      "preset: horse-trot-3cam\nframes: 12\ncameras:\n  count: 4\n  width_px: 640\n"
      "markers:\n  kind: sphere\n",
      "s.yaml", false);
  EXPECT_EQ(y.frames, 12);
  EXPECT_EQ(y.cameras.count, 4);
  EXPECT_EQ(y.cameras.width_px, 640);
  EXPECT_EQ(y.markers.kind, MarkerKind::kSphere);
  EXPECT_EQ(y.gait.style, "trot");  // from the preset
  const SceneOptions j = ParseSceneText(
      R"({"preset": "horse-trot-3cam", "frames": 12, "cameras": {"count": 4, "width_px": 640},
          "markers": {"kind": "sphere"}})",
      "s.json", true);
  EXPECT_EQ(FormatSceneYaml(j), FormatSceneYaml(y));

  meshsteer::testing::TempDir dir;
  {
    std::ofstream(dir / "scene.json") << R"({"preset": "biped-walk-4cam", "fps": 25})";
  }
  EXPECT_EQ(ReadSceneFile((dir / "scene.json").string()).fps, 25.0);
  {
    std::ofstream(dir / "scene.yaml") << "preset: biped-walk-4cam\nfps: 24\n";
  }
  EXPECT_EQ(ReadSceneFile((dir / "scene.yaml").string()).fps, 24.0);
}

TEST(SceneOptionsTest, ExplicitCameraList) {
  const SceneOptions o = ParseSceneText(
      "preset: horse-trot-3cam\ncameras:\n  list:\n"
      "    - {name: left, position_m: [-4, 2, 3], look_at_m: [0, 1, 0]}\n"
      "    - {name: right, position_m: [4, 2, 3], look_at_m: [0, 1, 0]}\n",
      "list.yaml", false);
  EXPECT_EQ(o.cameras.count, 2);
  const CameraRig rig = MakeSceneRig(o, EstimateCaptureVolume(o));
  ASSERT_EQ(rig.num_cameras(), 2);
  EXPECT_EQ(rig.cameras[1].name, "right");
  const Eigen::Vector3d eye = rig.cameras[1].cam_from_world.Inverse().translation;
  EXPECT_NEAR((eye - Eigen::Vector3d(4, 2, 3)).norm(), 0.0, 1e-12);
}

TEST(SceneOptionsTest, BadScenesNameTheProblem) {
  // Unknown keys, top level and nested.
  std::string e = ErrorOf("preset: horse-trot-3cam\nframez: 3\n");
  EXPECT_NE(e.find("bad.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("'framez'"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
  e = ErrorOf("cameras:\n  fxpx: 900\n");
  EXPECT_NE(e.find("'cameras.fxpx'"), std::string::npos) << e;
  e = ErrorOf(R"({"render": {"supersample": 2}})", true);
  EXPECT_NE(e.find("'render.supersample'"), std::string::npos) << e;
  // Impossible values.
  e = ErrorOf("preset: horse-trot-3cam\nfps: -30\n");
  EXPECT_NE(e.find("'fps'"), std::string::npos) << e;
  EXPECT_NE(e.find("-30"), std::string::npos) << e;
  e = ErrorOf("frames: 0\n");
  EXPECT_NE(e.find("'frames'"), std::string::npos) << e;
  e = ErrorOf("frames: 2.5\n");
  EXPECT_NE(e.find("'frames'"), std::string::npos) << e;
  e = ErrorOf("fps: thirty\n");
  EXPECT_NE(e.find("expected a number"), std::string::npos) << e;
  e = ErrorOf("markers:\n  kind: square\n");
  EXPECT_NE(e.find("'markers.kind'"), std::string::npos) << e;
  e = ErrorOf("gait:\n  style: gallop\ncreature:\n  kind: biped\n");
  EXPECT_NE(e.find("'gait.style'"), std::string::npos) << e;
  e = ErrorOf("preset: nope\n");
  EXPECT_NE(e.find("unknown preset 'nope'"), std::string::npos) << e;
  // Zero cameras (with video) and too many.
  e = ErrorOf("preset: horse-trot-3cam\ncameras:\n  count: 0\n");
  EXPECT_NE(e.find("'cameras.count'"), std::string::npos) << e;
  EXPECT_NE(e.find("found 0"), std::string::npos) << e;
  e = ErrorOf("preset: horse-trot-3cam\ncameras:\n  count: 9\n");
  EXPECT_NE(e.find("'cameras.count'"), std::string::npos) << e;
  e = ErrorOf("preset: horse-trot-3cam\ncameras:\n  list: []\n  count: 0\n");
  EXPECT_NE(e.find("cameras"), std::string::npos) << e;
  // A camera looking away from the volume.
  e = ErrorOf(
      "preset: horse-trot-3cam\ncameras:\n  list:\n"
      "    - {name: good, position_m: [-4, 2, 3], look_at_m: [0, 1, 0]}\n"
      "    - {name: away, position_m: [4, 2, 3], look_at_m: [8, 2, 6]}\n");
  EXPECT_NE(e.find("camera 'away'"), std::string::npos) << e;
  EXPECT_NE(e.find("sees nothing"), std::string::npos) << e;
  EXPECT_NE(e.find("cameras.list[1]"), std::string::npos) << e;
  // A ring aimed at the ceiling sees nothing either.
  e = ErrorOf("preset: horse-trot-3cam\ncameras:\n  target_height_m: 40\n");
  EXPECT_NE(e.find("sees nothing"), std::string::npos) << e;
  // Syntax errors.
  e = ErrorOf("cameras: [1, 2\n");
  EXPECT_NE(e.find("YAML syntax error"), std::string::npos) << e;
  e = ErrorOf("{\"fps\": }", true);
  EXPECT_NE(e.find("JSON syntax error"), std::string::npos) << e;
  EXPECT_THROW(ReadSceneFile("/nonexistent/scene.yaml"), InputError);
}

TEST(SceneOptionsTest, MeshOnlySceneNeedsNoCameras) {
  const SceneOptions o = PresetOptions("horse-gallop-mesh");
  EXPECT_FALSE(o.has_cameras());
  const SceneOptions p =
      ParseSceneText("preset: horse-gallop-mesh\ncameras:\n  count: 0\n", "m.yaml", false);
  EXPECT_FALSE(p.has_cameras());
  // A board scene without cameras is an error.
  EXPECT_NE(ErrorOf("preset: calib-aprilgrid-3cam\noutput:\n  video: none\n").find("output.video"),
            std::string::npos);
}

}  // namespace
}  // namespace meshsteer::scene
