// Test and benchmark helpers: rendered ground-truth scenes of tags and spheres (samples/render)
// and error statistics. Test-only: the detect library never links the renderer.
#ifndef MESHSTEER_VISION_DETECT_DETECT_TEST_SCENES_H_
#define MESHSTEER_VISION_DETECT_DETECT_TEST_SCENES_H_

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "samples/render/renderer.h"
#include "samples/render/test_scenes.h"
#include "tests/testing/testing.h"
#include "core/image_view.h"
#include "vision/detect/colour_marker_detector.h"

namespace meshsteer::detect::testing {

inline ImageView View(const render::Image8& img) {
  return ImageView{img.width, img.height, img.channels,
                   static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.channels),
                   img.data.data()};
}

// The scene generators and cameras are the renderer's (samples/render/test_scenes.h).
using render::testing::EyeOf;
using render::testing::RandomSphereScene;
using render::testing::RandomTagScene;
using render::testing::TagMarker;
using render::testing::TestCameras;

// A colour detector for the six colours of render::testing::SphereColours (ids 0..5).
inline ColourMarkerDetectorOptions SphereDetectorOptions() {
  ColourMarkerDetectorOptions o;
  for (int c = 0; c < 6; ++c) {
    ColourRange r;
    r.id = c;
    r.name = "c" + std::to_string(c);
    r.hue_deg = render::testing::SphereHuesDeg()[static_cast<std::size_t>(c)];
    r.hue_tolerance_deg = 18;
    o.colours.push_back(r);
  }
  return o;
}

// Ground truth of every tag: id -> (visible, corners 0..3 in AprilTag order, OpenCV pixels).
struct TagTruth {
  bool visible = false;
  Eigen::Vector2d corners[4];
};
inline std::map<int, TagTruth> TagTruths(const std::vector<render::PointTruth>& truth) {
  std::map<int, TagTruth> out;
  for (const render::PointTruth& p : truth) {
    if (p.target.rfind("tag", 0) != 0) continue;
    TagTruth& t = out[std::stoi(p.target.substr(3))];
    t.visible = p.visible;
    if (p.point_index >= 1 && p.point_index <= 4) t.corners[p.point_index - 1] = p.pixel;
  }
  return out;
}

}  // namespace meshsteer::detect::testing

#endif  // MESHSTEER_VISION_DETECT_DETECT_TEST_SCENES_H_
