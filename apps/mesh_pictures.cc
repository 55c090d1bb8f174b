#include "apps/mesh_pictures.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "samples/render/renderer.h"

namespace meshsteer {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Rotation taking the mesh's up axis to the renderer's +y (its floor and light are y-up).
Eigen::Matrix3d RenderFromMesh(const Eigen::Vector3d& up) {
  const Eigen::Vector3d u = up.normalized();
  return Eigen::Quaterniond::FromTwoVectors(u, Eigen::Vector3d::UnitY()).toRotationMatrix();
}

const cv::Scalar kBackground(58, 52, 48);  // BGR, dark slate

}  // namespace

Eigen::Vector3f LabelColourRgb(int label) {
  // Golden-ratio hue steps, alternating brightness: neighbouring labels stay distinguishable.
  const double hue = std::fmod(0.13 + 0.618033988749895 * label, 1.0) * 6.0;
  const double v = label % 2 == 0 ? 0.95 : 0.75, s = 0.65;
  const int i = static_cast<int>(hue);
  const double f = hue - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = v, g = t, b = p;
  switch (i % 6) {
    case 0: r = v; g = t; b = p; break;
    case 1: r = q; g = v; b = p; break;
    case 2: r = p; g = v; b = t; break;
    case 3: r = p; g = q; b = v; break;
    case 4: r = t; g = p; b = v; break;
    default: r = v; g = p; b = q; break;
  }
  return Eigen::Vector3f(static_cast<float>(r), static_cast<float>(g), static_cast<float>(b));
}

cv::Scalar LabelColourBgr(int label) {
  const Eigen::Vector3f c = LabelColourRgb(label) * 255.f;
  return cv::Scalar(c[2], c[1], c[0]);
}

RigCamera FrameMeshCamera(const MeshView& view, const Eigen::Matrix3Xd& points) {
  if (points.cols() == 0 || !points.allFinite())
    ThrowInputError("picture", "", "cannot frame an empty or non-finite mesh");
  if (view.width < 16 || view.height < 16) ThrowInputError("picture", "", "picture too small");
  const Eigen::Matrix3d r = RenderFromMesh(view.up);
  const Eigen::Matrix3Xd p = r * points;
  const Eigen::Vector3d lo = p.rowwise().minCoeff(), hi = p.rowwise().maxCoeff();
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double radius = view.radius > 0 ? view.radius : std::max(0.5 * (hi - lo).norm(), 1e-9);
  const double az = view.azimuth_deg * kPi / 180.0, el = view.elevation_deg * kPi / 180.0;
  // Direction from the centre towards the camera.
  const Eigen::Vector3d towards(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
  const double f = 1.2 * std::min(view.width, view.height);
  // Distance so the bounding sphere fits the smaller image side with a margin.
  const double half_fov = std::atan(0.5 * std::min(view.width, view.height) / f);
  const double distance = 1.08 * radius / std::sin(half_fov);
  const Eigen::Vector3d eye = centre + distance * towards;
  const Eigen::Vector3d z = (centre - eye).normalized();  // camera looks along +z
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitY());  // image x to the right (y down)
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d cam_from_render;
  cam_from_render.row(0) = x.transpose();
  cam_from_render.row(1) = y.transpose();
  cam_from_render.row(2) = z.transpose();
  RigCamera cam;
  cam.name = "picture";
  Camera::Params params;
  params << f, f, 0.5 * (view.width - 1), 0.5 * (view.height - 1), 0, 0, 0, 0, 0;
  cam.camera = Camera(view.width, view.height, params);
  const Eigen::Matrix3d cam_from_mesh = cam_from_render * r;
  cam.cam_from_world = Rigid3(cam_from_mesh, -cam_from_render * eye);
  return cam;
}

Eigen::Vector2d ProjectToPicture(const RigCamera& camera, const Eigen::Vector3d& point) {
  const auto px = camera.camera.Project(camera.cam_from_world * point);
  if (!px) return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  return *px;
}

cv::Mat RenderMeshPicture(const MeshView& view, const RigCamera& camera,
                          const MeshTopology& topology, const Eigen::Matrix3Xd& vertices,
                          const std::vector<int>* vertex_labels) {
  if (vertex_labels && static_cast<int>(vertex_labels->size()) != vertices.cols())
    ThrowInputError("picture", "", "one label per vertex expected");
  // The renderer's world is y-up; express the mesh and the camera there.
  const Eigen::Matrix3d r = RenderFromMesh(view.up);
  CameraRig rig;
  RigCamera cam = camera;
  cam.cam_from_world = Rigid3(Eigen::Matrix3d(camera.cam_from_world.rotation.toRotationMatrix() * r.transpose()),
                              camera.cam_from_world.translation);
  rig.cameras.push_back(cam);
  render::RenderOptions options;
  options.draw_background = false;
  options.clip_below_floor = false;
  options.optical_blur_sigma_px = 0.0;
  options.supersampling = 2;
  options.ambient = 0.35;
  options.diffuse = 0.65;
  const Eigen::Vector3d to_camera = -(cam.cam_from_world.rotation.inverse() * Eigen::Vector3d::UnitZ());
  options.light_direction_in_world = (to_camera + Eigen::Vector3d(0, 1.2, 0)).normalized();
  auto renderer = render::Renderer::Create(options, rig);

  const Eigen::Matrix3Xi tris = topology.Triangles();
  render::Scene scene;
  const Eigen::Matrix3Xd world = r * vertices;
  if (!vertex_labels) {
    render::SceneMesh m;
    m.name = "mesh";
    m.vertices_in_world_m = world;
    m.triangles = tris;
    m.albedo_rgb = Eigen::Vector3f(0.78f, 0.70f, 0.62f);
    scene.meshes.push_back(std::move(m));
  } else {
    const int num_labels = *std::max_element(vertex_labels->begin(), vertex_labels->end()) + 1;
    std::vector<std::vector<int>> by_label(std::max(num_labels, 0));
    for (int t = 0; t < tris.cols(); ++t) {
      const int l = (*vertex_labels)[tris(0, t)];
      if (l >= 0) by_label[l].push_back(t);
    }
    for (int l = 0; l < num_labels; ++l) {
      if (by_label[l].empty()) continue;
      render::SceneMesh m;
      m.name = "part" + std::to_string(l);
      m.vertices_in_world_m = world;
      m.triangles.resize(3, static_cast<Eigen::Index>(by_label[l].size()));
      for (size_t i = 0; i < by_label[l].size(); ++i) m.triangles.col(i) = tris.col(by_label[l][i]);
      m.albedo_rgb = LabelColourRgb(l);
      scene.meshes.push_back(std::move(m));
    }
  }
  const render::RenderedFrame frame = renderer->Render(0, scene, 0);
  cv::Mat image(frame.image.height, frame.image.width, CV_8UC3);
  std::copy(frame.image.data.begin(), frame.image.data.end(), image.data);
  // Nothing drawn = exact black: paint the background.
  for (int y = 0; y < image.rows; ++y) {
    auto* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < image.cols; ++x)
      if (row[x] == cv::Vec3b(0, 0, 0))
        row[x] = cv::Vec3b(static_cast<uchar>(kBackground[0]), static_cast<uchar>(kBackground[1]),
                           static_cast<uchar>(kBackground[2]));
  }
  return image;
}

std::vector<cv::Mat> RenderFrameRow(const MeshView& view, const MeshSequence& sequence, int count,
                                    const std::vector<int>* labels) {
  std::vector<cv::Mat> row;
  if (sequence.num_frames() == 0 || count < 1) return row;
  MeshView v = view;
  if (v.radius <= 0) {
    const Eigen::Matrix3Xd& first = sequence.frames.front();
    v.radius = 0.5 * (first.rowwise().maxCoeff() - first.rowwise().minCoeff()).norm();
  }
  const int shown = std::min(count, sequence.num_frames());
  for (int i = 0; i < shown; ++i) {
    const int f = shown > 1 ? i * (sequence.num_frames() - 1) / (shown - 1) : 0;
    const RigCamera cam = FrameMeshCamera(v, sequence.frames[f]);
    row.push_back(RenderMeshPicture(v, cam, sequence.topology, sequence.frames[f], labels));
  }
  return row;
}

cv::Mat ContactSheet(const std::vector<std::vector<cv::Mat>>& rows,
                     const std::vector<std::string>& row_titles) {
  int w = 0, h = 0;
  size_t cols = 0;
  for (const auto& row : rows) {
    cols = std::max(cols, row.size());
    for (const cv::Mat& m : row) {
      w = std::max(w, m.cols);
      h = std::max(h, m.rows);
    }
  }
  if (cols == 0 || w == 0) ThrowInputError("contact sheet", "", "no pictures");
  constexpr int kTitle = 30, kGap = 4;
  const int sheet_w = static_cast<int>(cols) * (w + kGap) + kGap;
  const int sheet_h = static_cast<int>(rows.size()) * (h + kTitle + kGap) + kGap;
  cv::Mat sheet(sheet_h, sheet_w, CV_8UC3, cv::Scalar(245, 245, 245));
  for (size_t r = 0; r < rows.size(); ++r) {
    const int y0 = kGap + static_cast<int>(r) * (h + kTitle + kGap);
    if (r < row_titles.size())
      cv::putText(sheet, row_titles[r], cv::Point(kGap + 4, y0 + 21), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                  cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
    for (size_t c = 0; c < rows[r].size(); ++c) {
      const cv::Mat& m = rows[r][c];
      cv::Mat bgr;
      if (m.channels() == 1) cv::cvtColor(m, bgr, cv::COLOR_GRAY2BGR); else bgr = m;
      bgr.copyTo(sheet(cv::Rect(kGap + static_cast<int>(c) * (w + kGap), y0 + kTitle, bgr.cols, bgr.rows)));
    }
  }
  return sheet;
}

cv::Mat LinePlot(const std::vector<double>& x, const std::vector<std::vector<double>>& series,
                 const std::vector<std::string>& series_names, const std::string& x_label,
                 const std::string& y_label, int width, int height) {
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (double v : x) { xmin = std::min(xmin, v); xmax = std::max(xmax, v); }
  for (const auto& s : series)
    for (double v : s)
      if (std::isfinite(v)) { ymin = std::min(ymin, v); ymax = std::max(ymax, v); }
  if (!(xmax > xmin)) { xmin -= 1; xmax += 1; }
  if (!(ymax > ymin)) { ymin -= 1; ymax += 1; }
  const int l = 60, r = 20, t = 20, b = 45;
  auto px = [&](double vx, double vy) {
    return cv::Point(static_cast<int>(l + (vx - xmin) / (xmax - xmin) * (width - l - r)),
                     static_cast<int>(height - b - (vy - ymin) / (ymax - ymin) * (height - t - b)));
  };
  cv::rectangle(img, cv::Point(l, t), cv::Point(width - r, height - b), cv::Scalar(120, 120, 120));
  char buf[64];
  for (int i = 0; i <= 4; ++i) {
    const double vy = ymin + (ymax - ymin) * i / 4, vx = xmin + (xmax - xmin) * i / 4;
    std::snprintf(buf, sizeof buf, "%.3g", vy);
    cv::putText(img, buf, cv::Point(4, px(xmin, vy).y + 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(60, 60, 60));
    std::snprintf(buf, sizeof buf, "%.3g", vx);
    cv::putText(img, buf, cv::Point(px(vx, ymin).x - 10, height - b + 16), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(60, 60, 60));
  }
  cv::putText(img, x_label, cv::Point(width / 2 - 40, height - 8), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
  cv::putText(img, y_label, cv::Point(l + 6, t + 14), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
  for (size_t s = 0; s < series.size(); ++s) {
    const cv::Scalar colour = LabelColourBgr(static_cast<int>(2 * s + 1)) * 0.8;
    for (size_t i = 0; i + 1 < x.size() && i + 1 < series[s].size(); ++i)
      if (std::isfinite(series[s][i]) && std::isfinite(series[s][i + 1]))
        cv::line(img, px(x[i], series[s][i]), px(x[i + 1], series[s][i + 1]), colour, 2, cv::LINE_AA);
    if (s < series_names.size())
      cv::putText(img, series_names[s], cv::Point(width - r - 220, t + 18 + 16 * static_cast<int>(s)),
                  cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
  }
  return img;
}

void WritePng(const std::string& path, const cv::Mat& image) {
  std::vector<uchar> bytes;
  if (image.empty() || !cv::imencode(".png", image, bytes))
    ThrowInputError(path, "", "cannot encode the picture as PNG");
  AtomicOutputFile file(path);
  file.stream().write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  file.Commit();
}

}  // namespace meshsteer
