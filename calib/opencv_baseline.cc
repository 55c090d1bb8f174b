#include "calib/opencv_baseline.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

namespace meshsteer::calib {

OpenCvBaselineSummary OpenCvBaseline(const Board& board, const std::vector<CameraDetections>& cams,
                                     int max_views) {
  const auto t0 = std::chrono::steady_clock::now();
  OpenCvBaselineSummary s;
  const Eigen::Matrix3Xd points = board.PointsInBoard();
  std::vector<cv::Mat> ks, ds;
  for (const CameraDetections& c : cams) {
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> img;
    std::vector<const ViewDetection*> usable;
    for (const ViewDetection& v : c.views)
      if (v.detection.size() >= 6) usable.push_back(&v);
    const double step = max_views > 0 ? std::max(1.0, double(usable.size()) / max_views) : 1.0;
    for (double x = 0; x < usable.size(); x += step) {
      const ViewDetection& v = *usable[static_cast<std::size_t>(x)];
      obj.emplace_back();
      img.emplace_back();
      for (int i = 0; i < v.detection.size(); ++i) {
        const Eigen::Vector3d p = points.col(v.detection.point_ids[i]);
        obj.back().emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
        img.back().emplace_back(static_cast<float>(v.detection.pixels_px[i].x()),
                                static_cast<float>(v.detection.pixels_px[i].y()));
      }
    }
    if (obj.size() < 3) {
      s.message = "camera '" + c.name + "': fewer than 3 views";
      return s;
    }
    cv::Mat k = cv::Mat::eye(3, 3, CV_64F), d;
    std::vector<cv::Mat> rv, tv;
    try {
      s.camera_rms_px.push_back(
          cv::calibrateCamera(obj, img, cv::Size(c.image_width_px, c.image_height_px), k, d, rv, tv));
    } catch (const cv::Exception& e) {
      s.message = "camera '" + c.name + "': calibrateCamera failed: " + e.msg;
      return s;
    }
    ks.push_back(k);
    ds.push_back(d);
    Eigen::Matrix3d ke;
    cv::cv2eigen(k, ke);
    Eigen::Matrix<double, 5, 1> de;
    for (int i = 0; i < 5; ++i) de[i] = d.at<double>(i);
    s.rig.cameras.push_back(
        {c.name, Camera::FromOpenCv(c.image_width_px, c.image_height_px, ke, de), Rigid3()});
  }
  for (std::size_t c = 1; c < cams.size(); ++c) {
    std::map<std::int64_t, const ViewDetection*> prev;
    for (const ViewDetection& v : cams[c - 1].views) prev[v.frame_index] = &v;
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> ia, ib;
    for (const ViewDetection& v : cams[c].views) {
      auto it = prev.find(v.frame_index);
      if (it == prev.end()) continue;
      std::map<int, Eigen::Vector2d> a;
      for (int i = 0; i < it->second->detection.size(); ++i)
        a[it->second->detection.point_ids[i]] = it->second->detection.pixels_px[i];
      std::vector<cv::Point3f> o;
      std::vector<cv::Point2f> pa, pb;
      for (int i = 0; i < v.detection.size(); ++i) {
        auto j = a.find(v.detection.point_ids[i]);
        if (j == a.end()) continue;
        const Eigen::Vector3d p = points.col(v.detection.point_ids[i]);
        o.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
        pa.emplace_back(static_cast<float>(j->second.x()), static_cast<float>(j->second.y()));
        pb.emplace_back(static_cast<float>(v.detection.pixels_px[i].x()),
                        static_cast<float>(v.detection.pixels_px[i].y()));
      }
      if (o.size() < 8) continue;
      obj.push_back(o), ia.push_back(pa), ib.push_back(pb);
    }
    if (obj.empty()) {
      s.message = "cameras '" + cams[c - 1].name + "' and '" + cams[c].name + "' share no views";
      return s;
    }
    cv::Mat r, t, e, f;
    try {
      s.stereo_rms_px.push_back(cv::stereoCalibrate(
          obj, ia, ib, ks[c - 1], ds[c - 1], ks[c], ds[c],
          cv::Size(cams[c].image_width_px, cams[c].image_height_px), r, t, e, f, cv::CALIB_FIX_INTRINSIC));
    } catch (const cv::Exception& ex) {
      s.message = "stereoCalibrate failed: " + ex.msg;
      return s;
    }
    Eigen::Matrix3d re;
    Eigen::Vector3d te;
    cv::cv2eigen(r, re);
    cv::cv2eigen(t, te);
    s.rig.cameras[c].cam_from_world =
        Rigid3(Eigen::Quaterniond(re).normalized(), te) * s.rig.cameras[c - 1].cam_from_world;
  }
  s.success = true;
  s.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

}  // namespace meshsteer::calib
