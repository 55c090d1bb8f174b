#include "vision/overlay/overlay.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "core/error.h"
#include "vision/capture/avi_writer.h"

namespace meshsteer::overlay {
namespace {

namespace fs = std::filesystem;

constexpr unsigned kAnyChannels = (1u << 1) | (1u << 3) | (1u << 4);
constexpr int kShift = 4;  // sub-pixel bits of the drawing calls
constexpr double kOne = 1 << kShift;

cv::Scalar ToScalar(const Bgr& c) { return cv::Scalar(c.b, c.g, c.r); }
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kWhite(255, 255, 255);

// Fixed-point point for the shift-aware drawing calls.
cv::Point Fixed(const Eigen::Vector2d& p) {
  return cv::Point(static_cast<int>(std::lround(p.x() * kOne)),
                   static_cast<int>(std::lround(p.y() * kOne)));
}

// The image as a BGR copy.
cv::Mat ToBgr(const ImageView& image) {
  const cv::Mat in(image.height, image.width, CV_8UC(image.channels),
                   const_cast<std::uint8_t*>(image.data), image.stride_bytes);
  cv::Mat bgr;
  if (image.channels == 1) {
    cv::cvtColor(in, bgr, cv::COLOR_GRAY2BGR);
  } else if (image.channels == 4) {
    cv::cvtColor(in, bgr, cv::COLOR_BGRA2BGR);
  } else {
    bgr = in.clone();
  }
  return bgr;
}

// Sizes derived from the image size.
struct Style {
  int radius_px = 10;
  int thickness = 2;
  double font_scale = 0.6;
  int font_thickness = 1;
  int line_height = 20;  // of one text line, pixels
};

Style MakeStyle(const OverlayOptions& options, int width, int height) {
  const double u = std::min(width, height) / 720.0;
  Style s;
  s.radius_px = options.marker_radius_px > 0 ? options.marker_radius_px
                                             : std::max(5, static_cast<int>(std::lround(10.0 * u)));
  s.thickness = std::max(1, static_cast<int>(std::lround(2.0 * u)));
  s.font_scale = std::max(0.4, 0.6 * u);
  s.font_thickness = std::max(1, static_cast<int>(std::lround(1.5 * u)));
  int baseline = 0;
  const cv::Size size =
      cv::getTextSize("Ag", cv::FONT_HERSHEY_SIMPLEX, s.font_scale, s.font_thickness, &baseline);
  s.line_height = size.height + baseline + std::max(2, static_cast<int>(std::lround(6.0 * u)));
  return s;
}

// Text with a dark outline, readable on any background. `origin` = left end of the baseline.
void OutlinedText(cv::Mat* image, const std::string& text, cv::Point origin, const Style& s,
                  const cv::Scalar& colour) {
  cv::putText(*image, text, origin, cv::FONT_HERSHEY_SIMPLEX, s.font_scale, kBlack,
              s.font_thickness + 2, cv::LINE_AA);
  cv::putText(*image, text, origin, cv::FONT_HERSHEY_SIMPLEX, s.font_scale, colour,
              s.font_thickness, cv::LINE_AA);
}

int TextWidth(const std::string& text, const Style& s) {
  int baseline = 0;
  return cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, s.font_scale, s.font_thickness, &baseline)
      .width;
}

// Shapes: a black stroke 2 px wider underneath, then the colour (LINE_8: exact colours).
void Ring(cv::Mat* image, const Eigen::Vector2d& centre, int radius, const Style& s,
          const cv::Scalar& colour) {
  cv::circle(*image, Fixed(centre), static_cast<int>(radius * kOne), kBlack, s.thickness + 2,
             cv::LINE_8, kShift);
  cv::circle(*image, Fixed(centre), static_cast<int>(radius * kOne), colour, s.thickness,
             cv::LINE_8, kShift);
}

void Segment(cv::Mat* image, const Eigen::Vector2d& a, const Eigen::Vector2d& b, int thickness,
             const cv::Scalar& colour, bool outline) {
  if (outline) cv::line(*image, Fixed(a), Fixed(b), kBlack, thickness + 2, cv::LINE_8, kShift);
  cv::line(*image, Fixed(a), Fixed(b), colour, thickness, cv::LINE_8, kShift);
}

void Cross(cv::Mat* image, const Eigen::Vector2d& centre, int half, const Style& s,
           const cv::Scalar& colour) {
  const Eigen::Vector2d dx(half, 0), dy(0, half);
  Segment(image, centre - dx, centre + dx, s.thickness + 2, kBlack, false);
  Segment(image, centre - dy, centre + dy, s.thickness + 2, kBlack, false);
  Segment(image, centre - dx, centre + dx, s.thickness, colour, false);
  Segment(image, centre - dy, centre + dy, s.thickness, colour, false);
}

std::string MarkerName(const std::vector<std::string>& names, MarkerId marker) {
  if (marker.value >= 0 && static_cast<std::size_t>(marker.value) < names.size() &&
      !names[marker.value].empty())
    return names[marker.value];
  return "#" + std::to_string(marker.value);
}

std::string Fixed2(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

// One legend item: a symbol in a colour and a text.
struct LegendItem {
  enum Symbol { kNone, kRing, kCross, kLine } symbol;
  cv::Scalar colour;
  std::string text;
};

void DrawLegend(cv::Mat* image, const Style& s, const std::string& header,
                const std::vector<LegendItem>& items) {
  const int pad = std::max(3, s.line_height / 4);
  const int symbol_w = 2 * s.radius_px + pad;
  // Lay the items out in lines that fit the width.
  std::vector<std::vector<std::pair<int, const LegendItem*>>> lines(1);
  int x = pad;
  for (const LegendItem& item : items) {
    const int w = (item.symbol == LegendItem::kNone ? 0 : symbol_w) + TextWidth(item.text, s);
    if (x > pad && x + w > image->cols - pad) {
      lines.emplace_back();
      x = pad;
    }
    lines.back().emplace_back(x, &item);
    x += w + 2 * pad;
  }
  const int num_lines = 1 + static_cast<int>(lines.size());
  const int band_h = std::min(image->rows, num_lines * s.line_height + pad);
  cv::Mat band = (*image)(cv::Rect(0, 0, image->cols, band_h));
  band *= 0.35;  // darken, keep the image visible under it
  auto baseline_y = [&](int line) { return (line + 1) * s.line_height - pad; };
  OutlinedText(image, header, cv::Point(pad, baseline_y(0)), s, kWhite);
  for (std::size_t l = 0; l < lines.size(); ++l) {
    const int y = baseline_y(static_cast<int>(l) + 1);
    const double cy = y - 0.35 * s.line_height;  // symbol centre, about mid text height
    for (const auto& [x0, item] : lines[l]) {
      int tx = x0;
      const Eigen::Vector2d c(x0 + s.radius_px, cy);
      switch (item->symbol) {
        case LegendItem::kRing:
          Ring(image, c, std::max(3, s.radius_px * 2 / 3), s, item->colour);
          break;
        case LegendItem::kCross:
          Cross(image, c, s.radius_px, s, item->colour);
          break;
        case LegendItem::kLine:
          Segment(image, c - Eigen::Vector2d(s.radius_px, 0), c + Eigen::Vector2d(s.radius_px, 0),
                  s.thickness, item->colour, true);
          break;
        case LegendItem::kNone:
          break;
      }
      if (item->symbol != LegendItem::kNone) tx += symbol_w;
      OutlinedText(image, item->text, cv::Point(tx, y), s, kWhite);
    }
  }
}

// The file name of a camera's video: unsafe characters become '_'.
std::string SafeFileStem(const std::string& camera_name) {
  std::string s = camera_name;
  for (char& ch : s) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '-' || ch == '_' || ch == '.';
    if (!ok) ch = '_';
  }
  return s;
}

}  // namespace

std::string OverlayOptions::Check() const {
  if (!(residual_scale > 0) || !std::isfinite(residual_scale))
    return "residual_scale must be a finite number > 0, found " + std::to_string(residual_scale);
  if (marker_radius_px < 0 || marker_radius_px > 1000)
    return "marker_radius_px must be 0 (automatic) or 1..1000, found " +
           std::to_string(marker_radius_px);
  return "";
}

std::string OverlayWriterOptions::Check() const {
  if (max_width < 0 || (max_width > 0 && max_width < 16))
    return "max_width must be 0 (never scale) or >= 16, found " + std::to_string(max_width);
  if (jpeg_quality < 1 || jpeg_quality > 100)
    return "jpeg_quality must be 1..100, found " + std::to_string(jpeg_quality);
  if (!(rate_hz > 0) || !std::isfinite(rate_hz) || rate_hz > 10000)
    return "rate_hz must be > 0 and <= 10000, found " + std::to_string(rate_hz);
  return "";
}

Bgr OverlayImage::at(int x, int y) const {
  MESHSTEER_CHECK(x >= 0 && y >= 0 && x < width && y < height)
      << "pixel (" << x << ", " << y << ") outside " << width << " x " << height;
  const std::uint8_t* p = &bgr[(static_cast<std::size_t>(y) * width + x) * 3];
  return Bgr{p[0], p[1], p[2]};
}

std::string OverlayHeader(const std::string& camera_name, std::int64_t frame_index,
                          double timestamp_s) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "  frame %lld  %.3f s", static_cast<long long>(frame_index),
                timestamp_s);
  return camera_name + buf;
}

OverlayImage DrawOverlay(const OverlayOptions& options, const ImageView& frame,
                         const RigCamera& camera, const FrameObservations& observations,
                         const MarkerFrame& markers, const std::vector<std::string>& marker_names,
                         const std::string& header, const std::vector<TagOutline>& tags) {
  if (const std::string why = options.Check(); !why.empty())
    ThrowInputError("overlay", "options", why);
  CheckImageOrThrow(frame, "overlay", kAnyChannels);
  const Camera& cam = camera.camera;
  if (frame.width != cam.width_px() || frame.height != cam.height_px())
    ThrowInputError("overlay", "camera '" + camera.name + "'",
                    "the frame is " + std::to_string(frame.width) + " x " +
                        std::to_string(frame.height) + " but the camera is calibrated for " +
                        std::to_string(cam.width_px()) + " x " + std::to_string(cam.height_px()));
  const int num_markers = static_cast<int>(markers.positions_m.cols());
  if (static_cast<int>(markers.valid.size()) != num_markers)
    ThrowInputError("overlay", "camera '" + camera.name + "'",
                    "the 3D markers have " + std::to_string(num_markers) + " positions but " +
                        std::to_string(markers.valid.size()) + " validity flags");

  cv::Mat image = ToBgr(frame);
  const Style s = MakeStyle(options, image.cols, image.rows);
  OverlayStats stats;

  // Reprojections of the valid 3D markers.
  std::vector<std::optional<Eigen::Vector2d>> reprojected(num_markers);
  for (int m = 0; m < num_markers; ++m) {
    if (!markers.valid[m] || !markers.positions_m.col(m).allFinite()) continue;
    const Eigen::Vector3d x_in_world = markers.positions_m.col(m);
    reprojected[m] = cam.Project(camera.cam_from_world * x_in_world);
    if (reprojected[m] && !reprojected[m]->allFinite()) reprojected[m].reset();
    if (reprojected[m]) {
      const Eigen::Vector2d& p = *reprojected[m];
      if (p.x() >= -0.5 && p.y() >= -0.5 && p.x() < image.cols - 0.5 && p.y() < image.rows - 0.5)
        ++stats.reprojected;
    }
  }
  auto reprojection_of = [&](MarkerId marker) -> const std::optional<Eigen::Vector2d>* {
    if (marker.value < 0 || marker.value >= num_markers) return nullptr;
    return reprojected[marker.value] ? &reprojected[marker.value] : nullptr;
  };
  auto triangulated = [&](MarkerId marker) {
    return marker.value >= 0 && marker.value < num_markers && markers.valid[marker.value];
  };

  // 1. Tag outlines.
  for (const TagOutline& t : tags) {
    bool finite = true;
    for (const Eigen::Vector2d& c : t.corners_px) finite = finite && c.allFinite();
    if (!finite) continue;
    std::vector<cv::Point> poly;
    for (const Eigen::Vector2d& c : t.corners_px) poly.push_back(Fixed(c));
    const cv::Scalar colour = ToScalar(
        num_markers == 0 || triangulated(t.marker) ? kDetectionColour : kUntriangulatedColour);
    cv::polylines(image, poly, true, colour, std::max(1, s.thickness / 2), cv::LINE_8, kShift);
  }

  // 2. Residual lines, under the marks.
  std::vector<char> detected_here(num_markers, 0);
  double residual_sum = 0.0;
  for (const Observation2D& o : observations.observations) {
    if (!o.pixel_px.allFinite()) continue;
    if (o.marker.value >= 0 && o.marker.value < num_markers) detected_here[o.marker.value] = 1;
    const auto* r = reprojection_of(o.marker);
    if (!r) continue;
    const Eigen::Vector2d delta = **r - o.pixel_px;
    const double residual = delta.norm();
    residual_sum += residual;
    stats.max_residual_px = std::max(stats.max_residual_px, residual);
    ++stats.residuals;
    Segment(&image, o.pixel_px, o.pixel_px + options.residual_scale * delta, s.thickness,
            ToScalar(kResidualColour), true);
  }
  if (stats.residuals > 0) stats.mean_residual_px = residual_sum / stats.residuals;

  // 3. Rings at the detections.
  for (const Observation2D& o : observations.observations) {
    if (!o.pixel_px.allFinite()) continue;
    ++stats.detections;
    const bool orange = num_markers > 0 && !triangulated(o.marker);
    if (orange) ++stats.untriangulated;
    Ring(&image, o.pixel_px, s.radius_px, s,
         ToScalar(orange ? kUntriangulatedColour : kDetectionColour));
  }

  // 4. Crosses at the reprojections.
  for (int m = 0; m < num_markers; ++m)
    if (reprojected[m])
      Cross(&image, *reprojected[m], s.radius_px, s, ToScalar(kReprojectionColour));

  // 5. Names: beside the ring (in its colour), or beside the cross of a marker not detected here.
  if (options.draw_names) {
    const int gap = s.radius_px + std::max(2, s.thickness * 2);
    for (const Observation2D& o : observations.observations) {
      if (!o.pixel_px.allFinite()) continue;
      const bool orange = num_markers > 0 && !triangulated(o.marker);
      const cv::Point at(static_cast<int>(std::lround(o.pixel_px.x())) + gap,
                         static_cast<int>(std::lround(o.pixel_px.y())) - gap / 2);
      OutlinedText(&image, MarkerName(marker_names, o.marker), at, s,
                   ToScalar(orange ? kUntriangulatedColour : kDetectionColour));
    }
    for (int m = 0; m < num_markers; ++m) {
      if (!reprojected[m] || detected_here[m]) continue;
      const cv::Point at(
          static_cast<int>(std::lround(reprojected[m]->x())) + gap,
          static_cast<int>(std::lround(reprojected[m]->y())) + gap + s.line_height / 2);
      OutlinedText(&image, MarkerName(marker_names, MarkerId(m)), at, s,
                   ToScalar(kReprojectionColour));
    }
  }

  // 6. Header and legend.
  if (options.draw_legend) {
    std::vector<LegendItem> items;
    items.push_back({LegendItem::kRing, ToScalar(kDetectionColour),
                     "detected " + std::to_string(stats.detections - stats.untriangulated)});
    if (num_markers > 0) {
      items.push_back({LegendItem::kRing, ToScalar(kUntriangulatedColour),
                       "2D only " + std::to_string(stats.untriangulated)});
      items.push_back({LegendItem::kCross, ToScalar(kReprojectionColour),
                       "reprojected " + std::to_string(stats.reprojected)});
      std::string residual = "residual ";
      if (stats.residuals > 0) {
        residual += "mean " + Fixed2(stats.mean_residual_px, 2) + " px, max " +
                    Fixed2(stats.max_residual_px, 2) + " px";
      } else {
        residual += "-";
      }
      if (options.residual_scale != 1.0) {
        char scale[32];
        std::snprintf(scale, sizeof(scale), " (lines x%g)", options.residual_scale);
        residual += scale;
      }
      items.push_back({LegendItem::kLine, ToScalar(kResidualColour), residual});
    } else {
      items.push_back({LegendItem::kNone, kWhite, "(no 3D markers)"});
    }
    DrawLegend(&image, s, header, items);
  }

  OverlayImage out;
  out.width = image.cols;
  out.height = image.rows;
  out.stats = stats;
  out.marker_radius_px = s.radius_px;
  out.bgr.resize(static_cast<std::size_t>(image.cols) * image.rows * 3);
  for (int y = 0; y < image.rows; ++y)
    std::memcpy(&out.bgr[static_cast<std::size_t>(y) * image.cols * 3], image.ptr(y),
                static_cast<std::size_t>(image.cols) * 3);
  return out;
}

// ---------------------------------------------------------------------------------------------
// OverlayWriter

struct OverlayWriter::Video {
  std::mutex mutex;  // guards everything below
  std::string camera_name;
  std::string path;
  int in_width = 0, in_height = 0;          // the first frame's size
  int out_width = 0, out_height = 0;        // as encoded
  std::unique_ptr<capture::AviWriter> avi;  // null once closed
  std::int64_t frames = 0;
  std::string error;
};

bool OverlayWriterSummary::ok() const {
  return std::all_of(videos.begin(), videos.end(),
                     [](const OverlayVideo& v) { return v.error.empty(); });
}

std::string OverlayWriterSummary::Message() const {
  std::string s;
  for (const OverlayVideo& v : videos) {
    s += v.path + ": " + std::to_string(v.frames) + " frames, " + std::to_string(v.width) + "x" +
         std::to_string(v.height);
    if (!v.error.empty()) s += ", " + v.error;
    s += "\n";
  }
  return s;
}

OverlayWriter::OverlayWriter(const std::string& dir, const OverlayWriterOptions& options)
    : dir_(dir), options_(options) {
  if (const std::string why = options.Check(); !why.empty())
    ThrowInputError(dir, "overlay options", why);
  if (dir.empty()) ThrowInputError("", "--overlay", "the overlay folder name is empty");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) ThrowInputError(dir, "", "cannot create the overlay folder: " + ec.message());
  if (!fs::is_directory(dir, ec))
    ThrowInputError(dir, "", "the overlay folder exists but is not a folder");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    ThrowInputError(dir, "",
                    std::string("cannot write into the overlay folder: ") + std::strerror(errno));
}

OverlayWriter::~OverlayWriter() {
  try {
    Close();
  } catch (...) {
  }
}

OverlayWriter::Video* OverlayWriter::FindOrOpen(const std::string& camera_name,
                                                const ImageView& image) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) ThrowInputError(dir_, "camera '" + camera_name + "'", "Write() after Close()");
  const auto it = videos_.find(camera_name);
  if (it != videos_.end()) return it->second.get();

  const std::string stem = SafeFileStem(camera_name);
  if (stem.empty() || stem == "." || stem == "..")
    ThrowInputError(dir_, "camera '" + camera_name + "'",
                    "the camera name does not make a file name");
  const std::string path = (fs::path(dir_) / (stem + "_overlay.avi")).string();
  for (const Video* v : order_)
    if (v->path == path)
      ThrowInputError(path, "camera '" + camera_name + "'",
                      "this file is already the overlay of camera '" + v->camera_name +
                          "'; give the cameras names that differ in letters or digits");
  auto video = std::make_unique<Video>();
  video->camera_name = camera_name;
  video->path = path;
  video->in_width = image.width;
  video->in_height = image.height;
  video->out_width = image.width;
  video->out_height = image.height;
  if (options_.max_width > 0 && image.width > options_.max_width) {
    video->out_width = options_.max_width;
    video->out_height =
        std::max(1, static_cast<int>(std::lround(static_cast<double>(image.height) *
                                                 options_.max_width / image.width)));
  }
  capture::AviWriterOptions avi;
  avi.width = static_cast<std::uint32_t>(video->out_width);
  avi.height = static_cast<std::uint32_t>(video->out_height);
  avi.codec = "MJPG";
  // The rate as a fraction in thousandths of a frame per second.
  const auto milli = static_cast<std::uint32_t>(std::lround(options_.rate_hz * 1000.0));
  const std::uint32_t g = std::gcd(std::max<std::uint32_t>(milli, 1), 1000u);
  avi.rate_numerator = std::max<std::uint32_t>(milli, 1) / g;
  avi.rate_denominator = 1000u / g;
  video->avi = std::make_unique<capture::AviWriter>(path, avi);  // InputError naming path
  Video* raw = video.get();
  videos_.emplace(camera_name, std::move(video));
  order_.push_back(raw);
  return raw;
}

std::string OverlayWriter::Write(const std::string& camera_name, const ImageView& image) {
  CheckImageOrThrow(image, "overlay", kAnyChannels);
  Video* v = FindOrOpen(camera_name, image);
  // The size was fixed by the first frame (no lock needed: never changes after opening).
  if (image.width != v->in_width || image.height != v->in_height) {
    std::int64_t next = 0;
    {
      std::lock_guard<std::mutex> lock(v->mutex);
      next = v->frames + 1;
    }
    ThrowInputError(v->path, AtFrame(static_cast<std::uint64_t>(next)),
                    "the frame is " + std::to_string(image.width) + " x " +
                        std::to_string(image.height) + " but camera '" + camera_name +
                        "' started with " + std::to_string(v->in_width) + " x " +
                        std::to_string(v->in_height));
  }
  // Encode outside any lock.
  cv::Mat bgr = ToBgr(image);
  if (v->out_width != v->in_width || v->out_height != v->in_height) {
    cv::Mat small;
    cv::resize(bgr, small, cv::Size(v->out_width, v->out_height), 0, 0, cv::INTER_AREA);
    bgr = small;
  }
  std::vector<std::uint8_t> jpeg;
  if (!cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality}))
    return v->path + ": JPEG encoding failed";
  std::lock_guard<std::mutex> lock(v->mutex);
  if (!v->avi) ThrowInputError(v->path, "camera '" + camera_name + "'", "Write() after Close()");
  if (!v->error.empty()) return v->error;
  const std::string why = v->avi->WriteFrame(jpeg.data(), jpeg.size());
  if (!why.empty()) {
    v->error = v->path + ": " + AtFrame(static_cast<std::uint64_t>(v->frames + 1)) + ": " + why +
               " (later frames of this camera are dropped)";
    return v->error;
  }
  ++v->frames;
  return "";
}

OverlayWriterSummary OverlayWriter::Close() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return summary_;
  closed_ = true;
  for (Video* v : order_) {
    std::lock_guard<std::mutex> video_lock(v->mutex);
    if (v->avi) {
      const std::string why = v->avi->Close();
      if (!why.empty() && v->error.empty()) v->error = v->path + ": " + why;
      v->avi.reset();
    }
    OverlayVideo out;
    out.camera_name = v->camera_name;
    out.path = v->path;
    out.width = v->out_width;
    out.height = v->out_height;
    out.frames = v->frames;
    out.error = v->error;
    summary_.frames += v->frames;
    summary_.videos.push_back(std::move(out));
  }
  return summary_;
}

}  // namespace meshsteer::overlay
