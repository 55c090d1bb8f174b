#include "samples/render/renderer.h"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <map>
#include <sstream>

#include <Eigen/Geometry>
#include <Eigen/LU>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include "core/error.h"
#include "samples/render/patterns.h"

namespace meshsteer::render {

using internal::BoxTexture;
using internal::PlanarPattern;

// ---------------------------------------------------------------------------------------------
// Tag bits from libapriltag (the same layout as apriltag_to_image()).

std::vector<std::uint8_t> Tag36h11Cells(int id, int* total_width, int* width_at_border) {
  struct Family {
    apriltag_family_t* f = tag36h11_create();
    ~Family() { tag36h11_destroy(f); }
  };
  static const Family family;
  const apriltag_family_t* f = family.f;
  if (id < 0 || id >= static_cast<int>(f->ncodes)) {
    ThrowInputError("", "tag36h11", "tag id must be in 0.." + std::to_string(f->ncodes - 1) +
                                        " (got " + std::to_string(id) + ")");
  }
  const int tw = f->total_width;
  std::vector<std::uint8_t> cells(static_cast<std::size_t>(tw) * tw, 0);
  // White ring outside the black border (for non-reversed-border families).
  const int white_w = f->width_at_border + (f->reversed_border ? 0 : 2);
  const int ws = (tw - white_w) / 2;
  for (int y = 0; y < tw; ++y) {
    for (int x = 0; x < tw; ++x) {
      const bool on_ring = (x == ws || x == ws + white_w - 1 || y == ws || y == ws + white_w - 1) &&
                           x >= ws && x < ws + white_w && y >= ws && y < ws + white_w;
      if (on_ring) cells[static_cast<std::size_t>(y) * tw + x] = 1;
    }
  }
  const int bs = (tw - f->width_at_border) / 2;
  const std::uint64_t code = f->codes[id];
  for (std::uint32_t i = 0; i < f->nbits; ++i) {
    if (code & (std::uint64_t{1} << (f->nbits - i - 1))) {
      cells[static_cast<std::size_t>(f->bit_y[i] + bs) * tw + f->bit_x[i] + bs] = 1;
    }
  }
  *total_width = tw;
  *width_at_border = f->width_at_border;
  return cells;
}

namespace {

constexpr std::uint16_t kIdNone = 0;
constexpr std::uint16_t kIdMesh = 1;
constexpr std::uint16_t kIdFirstObject = 2;  // markers, then boards
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kBlack = 0.05;  // reflectance of printed black
constexpr double kWhite = 0.90;  // reflectance of paper

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Rect {  // inclusive bounds
  int x0 = INT_MAX, y0 = INT_MAX, x1 = INT_MIN, y1 = INT_MIN;
  bool empty() const { return x0 > x1 || y0 > y1; }
  void Union(const Rect& r) {
    if (r.empty()) return;
    x0 = std::min(x0, r.x0);
    y0 = std::min(y0, r.y0);
    x1 = std::max(x1, r.x1);
    y1 = std::max(y1, r.y1);
  }
};

std::uint64_t Hash64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Smooth value noise in [0, 1].
double LatticeValue(std::int64_t i, std::int64_t j, std::uint64_t seed) {
  const std::uint64_t h = Hash64(seed ^ Hash64(static_cast<std::uint64_t>(i) * 0x1F1F1F1FULL ^
                                               Hash64(static_cast<std::uint64_t>(j))));
  return (h >> 11) * (1.0 / 9007199254740992.0);
}

double ValueNoise(double x, double y, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto i = static_cast<std::int64_t>(fx), j = static_cast<std::int64_t>(fy);
  double a = x - fx, b = y - fy;
  a = a * a * (3 - 2 * a);
  b = b * b * (3 - 2 * b);
  const double v00 = LatticeValue(i, j, seed), v10 = LatticeValue(i + 1, j, seed);
  const double v01 = LatticeValue(i, j + 1, seed), v11 = LatticeValue(i + 1, j + 1, seed);
  return (1 - b) * ((1 - a) * v00 + a * v10) + b * ((1 - a) * v01 + a * v11);
}

// Fractal noise in about [-0.5, 0.5]; octaves finer than ~2 footprints fade out (no aliasing).
double Fbm(double x, double y, double base_frequency, int octaves, double footprint,
           std::uint64_t seed) {
  double sum = 0, amp = 0.5, f = base_frequency;
  for (int o = 0; o < octaves; ++o) {
    const double period = 1.0 / f;
    const double fade = std::clamp(period / (4.0 * footprint) - 0.5, 0.0, 1.0);
    if (fade <= 0) break;
    sum += fade * amp * (ValueNoise(x * f, y * f, seed + o) - 0.5);
    amp *= 0.5;
    f *= 2.0;
  }
  return sum;
}

struct CameraData {
  RigCamera rig_camera;
  Eigen::Matrix3d r_cam_from_world;
  Eigen::Vector3d t_cam_from_world;
  Eigen::Vector3d centre_in_world;
  int out_w = 0, out_h = 0;
  int pin_w = 0, pin_h = 0;     // undistorted pinhole image (scale 1)
  double pin_cx = 0, pin_cy = 0;  // its principal point (fx, fy are the camera's)
  std::vector<float> map_x, map_y;  // pinhole coordinates of each output pixel (NaN: none)
  std::vector<float> background;    // BGR, DN
  // Distorted cameras (footprint resampling, see kFootprintMinSigma): per output pixel the
  // inverse covariance (a, b, c: d^T [a b; b c] d) of its Gaussian footprint in the pinhole
  // image, and the footprint's half-widths in pinhole pixels. Empty: B-spline resampling.
  std::vector<float> foot_a, foot_b, foot_c;
  std::vector<std::uint8_t> foot_rx, foot_ry;
  int foot_max_radius = 0;
};

// A camera as seen by the supersampled rasteriser.
struct SsView {
  const CameraData* cam = nullptr;
  Eigen::Matrix3d r;   // cam_from_world
  Eigen::Vector3d t;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // supersampled pinhole intrinsics
  int w = 0, h = 0;
  double near_m = 0.05;
  Eigen::Vector2d Project(const Eigen::Vector3d& x_in_cam) const {
    return {fx * x_in_cam.x() / x_in_cam.z() + cx, fy * x_in_cam.y() / x_in_cam.z() + cy};
  }
};

struct Workspace {
  // Supersampled buffers: stride ss_w.
  int ss_w = 0, ss_h = 0;
  std::vector<float> depth;           // z in camera, metres; +inf = empty
  std::vector<std::uint32_t> colour;  // premultiplied BGRA8 (A = coverage)
  std::vector<std::uint16_t> id;      // what the sample sees
  Rect ss_dirty;
  // Pinhole foreground: premultiplied B G R (DN) and alpha (0..1), stride pin_w.
  int pin_w = 0, pin_h = 0;
  std::vector<float> fg;
  Rect fg_dirty;
  std::vector<float> out;  // output BGR float, DN
  // Footprint resampling: summed-area table of the foreground's non-zero alpha over fg_dirty
  // ((w + 1) x (h + 1)), so output pixels whose footprint holds no foreground skip the weights.
  std::vector<std::int32_t> covered_sat;
  int triangles_drawn = 0;

  void Resize(int sw, int sh, int pw, int ph) {
    if (sw != ss_w || sh != ss_h) {
      ss_w = sw;
      ss_h = sh;
      const std::size_t n = static_cast<std::size_t>(sw) * sh;
      depth.assign(n, kInf);
      colour.assign(n, 0);
      id.assign(n, kIdNone);
      ss_dirty = Rect();
    }
    if (pw != pin_w || ph != pin_h) {
      pin_w = pw;
      pin_h = ph;
      fg.assign(static_cast<std::size_t>(pw) * ph * 4, 0.f);
      fg_dirty = Rect();
    }
  }
  void ClearSs() {
    if (ss_dirty.empty()) return;
    for (int y = ss_dirty.y0; y <= ss_dirty.y1; ++y) {
      const std::size_t o = static_cast<std::size_t>(y) * ss_w;
      std::fill(depth.begin() + o + ss_dirty.x0, depth.begin() + o + ss_dirty.x1 + 1, kInf);
      std::fill(colour.begin() + o + ss_dirty.x0, colour.begin() + o + ss_dirty.x1 + 1, 0u);
      std::fill(id.begin() + o + ss_dirty.x0, id.begin() + o + ss_dirty.x1 + 1, kIdNone);
    }
    ss_dirty = Rect();
  }
  void ClearFg() {
    if (fg_dirty.empty()) return;
    for (int y = fg_dirty.y0; y <= fg_dirty.y1; ++y) {
      const std::size_t o = (static_cast<std::size_t>(y) * pin_w) * 4;
      std::fill(fg.begin() + o + 4 * fg_dirty.x0, fg.begin() + o + 4 * (fg_dirty.x1 + 1), 0.f);
    }
    fg_dirty = Rect();
  }
};

std::uint32_t PackBgra(double b, double g, double r, double a = 255.0) {
  auto q = [](double v) {
    return static_cast<std::uint32_t>(std::clamp(v, 0.0, 255.0) + 0.5);
  };
  return q(b) | (q(g) << 8) | (q(r) << 16) | (q(a) << 24);
}

// Blends a fragment of coverage c (0..1) over the sample (premultiplied "over").
std::uint32_t BlendOver(std::uint32_t dst, double b, double g, double r, double c) {
  const double k = 1.0 - c;
  return PackBgra(c * b + k * (dst & 255), c * g + k * ((dst >> 8) & 255),
                  c * r + k * ((dst >> 16) & 255), c * 255.0 + k * (dst >> 24));
}

// A textured rectangle in camera coordinates: X(x, y) = origin + x ex + y ey for pattern
// coordinates (x, y) in [x0, x1] x [y0, y1]; the printed face looks along -(ex x ey).
struct Quad {
  Eigen::Vector3d origin, ex, ey;
  double x0, x1, y0, y1;
  const PlanarPattern* pattern = nullptr;  // nullptr: uniform white
  Eigen::Vector3d front_bgr;  // DN for reflectance 1 (shading included)
  Eigen::Vector3d back_bgr;   // DN, flat
  std::uint16_t id;
};

// Normalised Gaussian kernel of standard deviation sigma, radius ceil(3 sigma).
std::vector<float> GaussianKernel(double sigma) {
  if (!(sigma > 0)) return {1.0f};
  const int r = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<float> k(static_cast<std::size_t>(2 * r + 1));
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += std::exp(-0.5 * i * i / (sigma * sigma));
  for (int i = -r; i <= r; ++i) {
    k[static_cast<std::size_t>(i + r)] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)) / sum);
  }
  return k;
}

// The resampling of the pinhole image into the distorted output image (Composite) weighs the
// 3 x 3 pinhole pixels nearest each output pixel's ray by the quadratic B-spline. Its centroid
// is the ray's position exactly and its variance is 1/4 px^2 per axis whatever the ray's
// sub-pixel phase. Bilinear weights (used before) have an exact centroid too, but a variance
// a (1 - a) that changes with the phase a: where distortion makes the phase drift along an
// edge, the edge's blur changed from pixel to pixel, and the blurred edge moved by up to
// ~0.05 px against the ground truth (a tag side near the edge of a k1 = -0.28 image).
constexpr double kResampleVariance = 0.25;

// In a distorted camera the pinhole image is stretched against the output: near the corners of
// a k1 = -0.28 image one output pixel spans about 2 pinhole pixels radially. A fixed blur in
// pinhole pixels is then too narrow in output pixels there, and the output undersamples the
// pinhole image (edges wave by ~0.1 px along their length). Distorted cameras therefore take
// the whole optical blur at the resampling: each output pixel weighs the pinhole pixels by a
// Gaussian of covariance sigma^2 J J^T (J: the Jacobian of the pinhole position by the output
// position), i.e. sigma in output pixels in every direction, with the weights' centroid moved
// onto the ray (to first order: a linear tilt of the weights). A sampled Gaussian keeps its variance to +-2.5 % over the sub-pixel phase
// for sigma >= 0.6 px; below that (sharper renders) the B-spline path is kept.
constexpr double kFootprintMinSigma = 0.6;

// The Gaussian blur applied to the pinhole image before resampling: it makes up the optical
// blur's variance less what the resampling adds (so the output's blur is sigma wherever the ray
// falls; at least 0.5 px). Small variances get a 3-tap kernel of that exact variance (a sampled
// Gaussian of sigma < 0.7 has far less variance than sigma^2).
std::vector<float> PreBlurKernel(double optical_sigma_px) {
  const double v = optical_sigma_px * optical_sigma_px - kResampleVariance;
  if (!(v > 0)) return {1.0f};
  if (v < 0.5) {
    const auto side = static_cast<float>(0.5 * v);
    return {side, static_cast<float>(1.0 - v), side};
  }
  return GaussianKernel(std::sqrt(v));
}

// Separable blur of an interleaved float image (w x h, c channels) inside `rect` (inclusive),
// reading beyond the rect as it is and clamping at the image border. tmp: scratch.
void BlurRect(std::vector<float>* img, int w, int h, int c, const Rect& rect,
              const std::vector<float>& kernel, std::vector<float>* tmp) {
  const int r = static_cast<int>(kernel.size() / 2);
  if (r == 0 || rect.empty()) return;
  const int rw = rect.x1 - rect.x0 + 1, rh = rect.y1 - rect.y0 + 1;
  // Horizontal pass over rows y0 - r .. y1 + r (needed by the vertical pass), into tmp.
  const int ty0 = std::max(0, rect.y0 - r), ty1 = std::min(h - 1, rect.y1 + r);
  tmp->assign(static_cast<std::size_t>(ty1 - ty0 + 1) * rw * c, 0.f);
  for (int y = ty0; y <= ty1; ++y) {
    const float* src = img->data() + static_cast<std::size_t>(y) * w * c;
    float* dst = tmp->data() + static_cast<std::size_t>(y - ty0) * rw * c;
    for (int x = rect.x0; x <= rect.x1; ++x) {
      for (int k = -r; k <= r; ++k) {
        const int xx = std::clamp(x + k, 0, w - 1);
        const float kv = kernel[static_cast<std::size_t>(k + r)];
        for (int ch = 0; ch < c; ++ch) dst[(x - rect.x0) * c + ch] += kv * src[xx * c + ch];
      }
    }
  }
  for (int y = rect.y0; y <= rect.y1; ++y) {
    float* dst = img->data() + (static_cast<std::size_t>(y) * w + rect.x0) * c;
    std::fill(dst, dst + static_cast<std::size_t>(rw) * c, 0.f);
    for (int k = -r; k <= r; ++k) {
      const int yy = std::clamp(y + k, ty0, ty1);
      const float kv = kernel[static_cast<std::size_t>(k + r)];
      const float* src = tmp->data() + static_cast<std::size_t>(yy - ty0) * rw * c;
      for (int i = 0; i < rw * c; ++i) dst[i] += kv * src[i];
    }
  }
  (void)rh;
}

}  // namespace

struct Renderer::Impl {
  RenderOptions options;
  CameraRig rig;
  std::vector<CameraData> cameras;
  Workspace ws;
  int ws_camera = -1;
  Eigen::Vector3d light_in_world;
  std::map<int, std::unique_ptr<PlanarPattern>> tag_patterns;
  std::vector<float> blur_kernel;             // the pinhole image's (PreBlurKernel)
  std::vector<float> background_blur_kernel;  // the background's, in output pixels (not resampled)
  std::vector<float> blur_tmp;

  const PlanarPattern* TagPattern(int tag_id) {
    auto it = tag_patterns.find(tag_id);
    if (it != tag_patterns.end()) return it->second.get();
    const double cell = options.tag_size_m / 8.0;  // tag36h11: width_at_border 8, total 10
    auto p = std::make_unique<internal::TexturePattern>(internal::Tag36h11Texture(tag_id),
                                                        1.0 / cell, -5 * cell, -5 * cell);
    const PlanarPattern* raw = p.get();
    tag_patterns.emplace(tag_id, std::move(p));
    return raw;
  }

  void PrepareCamera(const RigCamera& rc);
  void PrepareFootprints(const std::vector<double>& ux, const std::vector<double>& uy,
                         CameraData* cam) const;
  Eigen::Vector3d BackgroundColour(const CameraData& cam, const Eigen::Vector3d& dir_in_world,
                                   double footprint_per_m) const;
  SsView MakeView(int camera_index) {
    const CameraData& cam = cameras[static_cast<std::size_t>(camera_index)];
    const int s = options.supersampling;
    SsView v;
    v.cam = &cam;
    v.r = cam.r_cam_from_world;
    v.t = cam.t_cam_from_world;
    v.fx = s * cam.rig_camera.camera.fx();
    v.fy = s * cam.rig_camera.camera.fy();
    v.cx = s * (cam.pin_cx + 0.5) - 0.5;
    v.cy = s * (cam.pin_cy + 0.5) - 0.5;
    v.w = cam.pin_w * s;
    v.h = cam.pin_h * s;
    v.near_m = options.near_m;
    if (ws_camera != camera_index) {
      // Buffers may change stride: clear the dirty parts with the old stride first.
      ws.ClearSs();
      ws.ClearFg();
      ws.Resize(v.w, v.h, cam.pin_w, cam.pin_h);
      ws_camera = camera_index;
    }
    return v;
  }

  void ValidateScene(const Scene& scene) const;
  void Rasterise(const SsView& v, const Scene& scene);
  void RasteriseMesh(const SsView& v, const SceneMesh& mesh);
  void RasteriseSphere(const SsView& v, const Eigen::Vector3d& centre_in_cam, double radius,
                       const Eigen::Vector3f& rgb, std::uint16_t id);
  void RasteriseQuad(const SsView& v, const Quad& q);
  std::vector<PointTruth> Truth(const SsView& v, const Scene& scene) const;
  void DownsampleAccumulate(float weight);
  void Composite(const CameraData& cam);

  double Shade(const Eigen::Vector3d& normal_in_world) const {
    return options.ambient + options.diffuse * std::max(0.0, normal_in_world.dot(light_in_world));
  }
};

namespace {

std::string JoinWhy(const std::ostringstream& why) {
  std::string s = why.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

bool Pos(double v) { return std::isfinite(v) && v > 0; }

// Card frame of a tag marker, in world: centre, x axis (tangent), y axis (down), normal.
struct TagFrame {
  Eigen::Vector3d centre, ex, ey, normal;
};

bool MakeTagFrame(const SceneMarker& m, double offset_m, TagFrame* f) {
  const Eigen::Vector3d n = m.normal_in_world.normalized();
  Eigen::Vector3d t = m.tangent_in_world - m.tangent_in_world.dot(n) * n;
  if (!(t.norm() > 1e-9) || !n.allFinite()) return false;
  t.normalize();
  f->normal = n;
  f->ex = t;
  f->ey = t.cross(n);  // "down" as seen from the front: ex x ey = -n
  f->centre = m.position_in_world_m + offset_m * n;
  return true;
}

}  // namespace

std::string RenderOptions::Check() const {
  std::ostringstream why;
  if (supersampling < 1 || supersampling > 4) {
    why << "supersampling must be 1..4 (got " << supersampling << "); ";
  }
  if (!Pos(near_m)) why << "near_m must be positive (got " << near_m << "); ";
  if (!light_direction_in_world.allFinite() || !(light_direction_in_world.norm() > 0)) {
    why << "light_direction_in_world must be a finite non-zero vector; ";
  }
  if (!(std::isfinite(ambient) && ambient >= 0) || !(std::isfinite(diffuse) && diffuse >= 0)) {
    why << "ambient and diffuse must be >= 0; ";
  }
  if (!Pos(tag_size_m)) why << "tag_size_m must be positive (got " << tag_size_m << "); ";
  if (!(std::isfinite(tag_border_m) && tag_border_m >= tag_size_m / 8 - 1e-12)) {
    why << "tag_border_m must be >= tag_size_m / 8 (the tag's white ring; got " << tag_border_m
        << "); ";
  }
  if (!(std::isfinite(tag_offset_m) && tag_offset_m >= 0)) why << "tag_offset_m must be >= 0; ";
  if (!Pos(sphere_radius_m)) {
    why << "sphere_radius_m must be positive (got " << sphere_radius_m << "); ";
  }
  if (!(std::isfinite(sphere_gap_m) && sphere_gap_m >= 0)) why << "sphere_gap_m must be >= 0; ";
  if (!Pos(room_half_x_m) || !Pos(room_half_z_m) || !Pos(room_height_m)) {
    why << "room sizes must be positive; ";
  }
  if (!(std::isfinite(optical_blur_sigma_px) && optical_blur_sigma_px >= 0 &&
        optical_blur_sigma_px <= 5)) {
    why << "optical_blur_sigma_px must be in [0, 5] (got " << optical_blur_sigma_px << "); ";
  }
  if (!(std::isfinite(max_pinhole_scale) && max_pinhole_scale >= 1 && max_pinhole_scale <= 8)) {
    why << "max_pinhole_scale must be in [1, 8] (got " << max_pinhole_scale << "); ";
  }
  const std::string e = effects.Check();
  if (!e.empty()) why << "effects: " << e << "; ";
  return JoinWhy(why);
}

// ---------------------------------------------------------------------------------------------
// Per-camera precomputation.

void Renderer::Impl::PrepareCamera(const RigCamera& rc) {
  CameraData cam;
  cam.rig_camera = rc;
  cam.r_cam_from_world = rc.cam_from_world.rotation.normalized().toRotationMatrix();
  cam.t_cam_from_world = rc.cam_from_world.translation;
  cam.centre_in_world = -cam.r_cam_from_world.transpose() * cam.t_cam_from_world;
  const Camera& c = rc.camera;
  cam.out_w = c.width_px();
  cam.out_h = c.height_px();
  const std::size_t n = static_cast<std::size_t>(cam.out_w) * cam.out_h;
  cam.map_x.assign(n, std::numeric_limits<float>::quiet_NaN());
  cam.map_y.assign(n, std::numeric_limits<float>::quiet_NaN());
  // Undistorted coordinates (fx x + cx, fy y + cy) of every output pixel.
  std::vector<double> ux(n, std::nan("")), uy(n, std::nan(""));
  const double sx = options.max_pinhole_scale;
  const double lim_x0 = -0.5 * (sx - 1) * cam.out_w, lim_x1 = cam.out_w * (1 + 0.5 * (sx - 1));
  const double lim_y0 = -0.5 * (sx - 1) * cam.out_h, lim_y1 = cam.out_h * (1 + 0.5 * (sx - 1));
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  for (int y = 0; y < cam.out_h; ++y) {
    for (int x = 0; x < cam.out_w; ++x) {
      const auto ray = c.Unproject(Eigen::Vector2d(x, y));
      if (!ray) continue;
      const double u = c.fx() * (*ray)[0] + c.cx(), v = c.fy() * (*ray)[1] + c.cy();
      if (!(u >= lim_x0 && u <= lim_x1 && v >= lim_y0 && v <= lim_y1)) continue;
      // Reject pixels beyond the fold of the distortion polynomial (round trip must hold).
      const auto back = c.Project(Eigen::Vector3d((*ray)[0], (*ray)[1], 1.0));
      if (!back || (std::abs((*back)[0] - x) > 1e-6 || std::abs((*back)[1] - y) > 1e-6)) continue;
      const std::size_t i = static_cast<std::size_t>(y) * cam.out_w + x;
      ux[i] = u;
      uy[i] = v;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
  }
  if (!(umin <= umax)) {
    ThrowInputError("", "camera '" + rc.name + "'", "no pixel of the image can be undistorted");
  }
  constexpr int kMargin = 3;
  cam.pin_cx = c.cx() - std::floor(umin) + kMargin;
  cam.pin_cy = c.cy() - std::floor(vmin) + kMargin;
  cam.pin_w = static_cast<int>(std::ceil(umax) - std::floor(umin)) + 2 * kMargin + 1;
  cam.pin_h = static_cast<int>(std::ceil(vmax) - std::floor(vmin)) + 2 * kMargin + 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(ux[i])) continue;
    cam.map_x[i] = static_cast<float>(ux[i] - c.cx() + cam.pin_cx);
    cam.map_y[i] = static_cast<float>(uy[i] - c.cy() + cam.pin_cy);
  }
  if (c.params().tail<5>().cwiseAbs().maxCoeff() > 0 &&
      options.optical_blur_sigma_px >= kFootprintMinSigma - 1e-9)
    PrepareFootprints(ux, uy, &cam);
  // Background: ray cast per output pixel.
  cam.background.assign(3 * n, 0.f);
  if (options.draw_background) {
    const Eigen::Matrix3d world_from_cam = cam.r_cam_from_world.transpose();
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isnan(ux[i])) continue;
      const Eigen::Vector3d ray((ux[i] - c.cx()) / c.fx(), (uy[i] - c.cy()) / c.fy(), 1.0);
      // Footprint of a pixel per metre of distance (approximately).
      const double fp = ray.norm() / c.fx();
      const Eigen::Vector3d bgr = BackgroundColour(cam, world_from_cam * ray, fp);
      for (int k = 0; k < 3; ++k) cam.background[3 * i + k] = static_cast<float>(bgr[k]);
    }
    BlurRect(&cam.background, cam.out_w, cam.out_h, 3, Rect{0, 0, cam.out_w - 1, cam.out_h - 1},
             background_blur_kernel, &blur_tmp);
  }
  cameras.push_back(std::move(cam));
}

Eigen::Vector3d Renderer::Impl::BackgroundColour(const CameraData& cam,
                                                 const Eigen::Vector3d& dir_in_world,
                                                 double footprint_per_m) const {
  const Eigen::Vector3d o = cam.centre_in_world;
  const Eigen::Vector3d d = dir_in_world;
  // Nearest exit of the room box along the ray (camera inside); 0 floor, 1 ceiling, 2 x, 3 z.
  double t_best = 1e300;
  int surface = -1;
  auto consider = [&](double t, int s) {
    if (t > 1e-9 && t < t_best) {
      t_best = t;
      surface = s;
    }
  };
  if (d.y() < 0) consider(-o.y() / d.y(), 0);
  if (d.y() > 0) consider((options.room_height_m - o.y()) / d.y(), 1);
  if (d.x() != 0) consider(((d.x() > 0 ? 1 : -1) * options.room_half_x_m - o.x()) / d.x(), 2);
  if (d.z() != 0) consider(((d.z() > 0 ? 1 : -1) * options.room_half_z_m - o.z()) / d.z(), 3);
  const std::uint64_t seed = options.background_seed;
  if (surface < 0) return Eigen::Vector3d(40, 40, 40);
  const Eigen::Vector3d p = o + t_best * d;
  const double footprint = t_best * footprint_per_m;
  double r, g, b;
  if (surface == 0) {
    // Concrete-like floor: soft multi-scale noise, warm grey. No edges or corners.
    const double n1 = Fbm(p.x(), p.z(), 0.6, 7, footprint, seed);
    const double n2 = Fbm(p.x() + 17.3, p.z() - 4.1, 0.15, 3, footprint, seed + 100);
    const double base = 0.46 + 0.35 * n1 + 0.25 * n2;
    r = base * 1.05;
    g = base * 0.98;
    b = base * 0.88;
    const double light = options.ambient + options.diffuse * std::max(0.0, light_in_world.y());
    r *= light;
    g *= light;
    b *= light;
  } else if (surface == 1) {
    r = g = b = 0.80;
  } else {
    // Plaster walls: vertical gradient, low-contrast blotches, a soft darker band near the floor.
    const double h = surface == 2 ? p.z() : p.x();
    const double n1 = Fbm(h, p.y(), 0.8, 6, footprint, seed + 200);
    const double grad = 0.70 + 0.12 * std::clamp(p.y() / options.room_height_m, 0.0, 1.0);
    const double band = 1.0 - 0.25 * std::exp(-std::pow((p.y() - 0.08) / 0.08, 2.0));
    const double tint = surface == 2 ? 1.0 : 0.96;
    const double base = (grad + 0.18 * n1) * band;
    r = base * 0.98 * tint;
    g = base * 0.95;
    b = base * 0.86 / tint;
  }
  return 255.0 * Eigen::Vector3d(std::clamp(b, 0.0, 1.0), std::clamp(g, 0.0, 1.0),
                                 std::clamp(r, 0.0, 1.0));
}

// ---------------------------------------------------------------------------------------------
// Rasterisation.

void Renderer::Impl::ValidateScene(const Scene& scene) const {
  const std::size_t objects = scene.markers.size() + scene.boards.size();
  if (objects + kIdFirstObject > 65535) {
    ThrowInputError("", "scene", "at most 65533 markers + boards (got " + std::to_string(objects) + ")");
  }
  for (const SceneMesh& m : scene.meshes) {
    if (!m.vertices_in_world_m.allFinite()) {
      ThrowInputError("", "mesh '" + m.name + "'", "vertices must be finite");
    }
    const Eigen::Index nv = m.vertices_in_world_m.cols();
    if (m.triangles.size() > 0 && (m.triangles.minCoeff() < 0 || m.triangles.maxCoeff() >= nv)) {
      ThrowInputError("", "mesh '" + m.name + "'",
                      "triangle vertex indices must be in 0.." + std::to_string(nv - 1));
    }
    if (!m.albedo_rgb.allFinite()) ThrowInputError("", "mesh '" + m.name + "'", "albedo must be finite");
  }
  for (const SceneMarker& m : scene.markers) {
    if (!m.position_in_world_m.allFinite() || !m.normal_in_world.allFinite() ||
        !m.tangent_in_world.allFinite() || !(m.normal_in_world.norm() > 1e-12)) {
      ThrowInputError("", "marker '" + m.name + "'",
                      "position, normal and tangent must be finite and the normal non-zero");
    }
    if (m.style == MarkerStyle::kAprilTag) {
      TagFrame f;
      if (!MakeTagFrame(m, 0.0, &f)) {
        ThrowInputError("", "marker '" + m.name + "'", "tangent must not be parallel to the normal");
      }
      if (m.tag_id < 0 || m.tag_id > 586) {
        ThrowInputError("", "marker '" + m.name + "'",
                        "tag36h11 id must be in 0..586 (got " + std::to_string(m.tag_id) + ")");
      }
    } else if (!m.colour_rgb.allFinite()) {
      ThrowInputError("", "marker '" + m.name + "'", "colour must be finite");
    }
  }
  for (const SceneBoard& b : scene.boards) {
    const std::string why = CheckBoardSpec(b.spec);
    if (!why.empty()) ThrowInputError("", "board '" + b.name + "'", why);
    if (!b.world_from_board.rotation.coeffs().allFinite() ||
        !b.world_from_board.translation.allFinite() ||
        !(b.world_from_board.rotation.norm() > 1e-12)) {
      ThrowInputError("", "board '" + b.name + "'", "world_from_board must be finite");
    }
  }
}

void Renderer::Impl::RasteriseMesh(const SsView& v, const SceneMesh& mesh) {
  const Eigen::Index nv = mesh.vertices_in_world_m.cols();
  const Eigen::Index nt = mesh.triangles.cols();
  if (nv == 0 || nt == 0) return;
  // Area-weighted vertex normals and Lambert shading in world.
  Eigen::Matrix3Xd normals = Eigen::Matrix3Xd::Zero(3, nv);
  for (Eigen::Index t = 0; t < nt; ++t) {
    const Eigen::Vector3i tri = mesh.triangles.col(t);
    const Eigen::Vector3d a = mesh.vertices_in_world_m.col(tri[0]);
    const Eigen::Vector3d n = (mesh.vertices_in_world_m.col(tri[1]) - a)
                                  .cross(mesh.vertices_in_world_m.col(tri[2]) - a);
    for (int k = 0; k < 3; ++k) normals.col(tri[k]) += n;
  }
  struct V {
    float sx, sy, inv_z, b, g, r, y_over_z;
    bool ok;
  };
  std::vector<V> vs(static_cast<std::size_t>(nv));
  const Eigen::Vector3d albedo = mesh.albedo_rgb.cast<double>() * 255.0;
  for (Eigen::Index i = 0; i < nv; ++i) {
    const Eigen::Vector3d xw = mesh.vertices_in_world_m.col(i);
    const Eigen::Vector3d xc = v.r * xw + v.t;
    V& o = vs[static_cast<std::size_t>(i)];
    o.ok = xc.z() >= v.near_m;
    const double nn = normals.col(i).norm();
    const double shade = nn > 0 ? Shade(normals.col(i) / nn) : options.ambient;
    o.b = static_cast<float>(albedo[2] * shade);
    o.g = static_cast<float>(albedo[1] * shade);
    o.r = static_cast<float>(albedo[0] * shade);
    if (!o.ok) continue;
    o.inv_z = static_cast<float>(1.0 / xc.z());
    o.sx = static_cast<float>(v.fx * xc.x() / xc.z() + v.cx);
    o.sy = static_cast<float>(v.fy * xc.y() / xc.z() + v.cy);
    o.y_over_z = static_cast<float>(xw.y() / xc.z());
  }
  const bool clip_floor = options.clip_below_floor;
  Rect dirty;
  int drawn = 0;
  for (Eigen::Index t = 0; t < nt; ++t) {
    const V* p0 = &vs[static_cast<std::size_t>(mesh.triangles(0, t))];
    const V* p1 = &vs[static_cast<std::size_t>(mesh.triangles(1, t))];
    const V* p2 = &vs[static_cast<std::size_t>(mesh.triangles(2, t))];
    if (!p0->ok || !p1->ok || !p2->ok) continue;
    double area = (static_cast<double>(p1->sx) - p0->sx) * (static_cast<double>(p2->sy) - p0->sy) -
                  (static_cast<double>(p1->sy) - p0->sy) * (static_cast<double>(p2->sx) - p0->sx);
    if (std::abs(area) < 1e-9) continue;
    if (area < 0) {
      std::swap(p1, p2);
      area = -area;
    }
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({p0->sx, p1->sx, p2->sx}))));
    const int x1 = std::min(v.w - 1, static_cast<int>(std::floor(std::max({p0->sx, p1->sx, p2->sx}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({p0->sy, p1->sy, p2->sy}))));
    const int y1 = std::min(v.h - 1, static_cast<int>(std::floor(std::max({p0->sy, p1->sy, p2->sy}))));
    if (x0 > x1 || y0 > y1) continue;
    ++drawn;
    dirty.Union(Rect{x0, y0, x1, y1});
    const float inv_area = static_cast<float>(1.0 / area);
    // Edge functions w_k(x, y) = A_k x + B_k y + C_k, weight of vertex k.
    auto edge = [&](const V* a, const V* b, float* ea, float* eb, float* ec) {
      *ea = (a->sy - b->sy) * inv_area;
      *eb = (b->sx - a->sx) * inv_area;
      *ec = (a->sx * b->sy - a->sy * b->sx) * inv_area;
    };
    float a0, b0, c0, a1, b1, c1, a2, b2, c2;
    edge(p1, p2, &a0, &b0, &c0);
    edge(p2, p0, &a1, &b1, &c1);
    edge(p0, p1, &a2, &b2, &c2);
    for (int y = y0; y <= y1; ++y) {
      float w0 = a0 * x0 + b0 * y + c0;
      float w1 = a1 * x0 + b1 * y + c1;
      float w2 = a2 * x0 + b2 * y + c2;
      const std::size_t row = static_cast<std::size_t>(y) * v.w;
      for (int x = x0; x <= x1; ++x, w0 += a0, w1 += a1, w2 += a2) {
        if (w0 < -1e-6f || w1 < -1e-6f || w2 < -1e-6f) continue;
        const float inv_z = w0 * p0->inv_z + w1 * p1->inv_z + w2 * p2->inv_z;
        const float z = 1.0f / inv_z;
        const std::size_t i = row + x;
        if (!(z < ws.depth[i])) continue;
        if (clip_floor &&
            (w0 * p0->y_over_z + w1 * p1->y_over_z + w2 * p2->y_over_z) * z < 0.0f) {
          continue;
        }
        ws.depth[i] = z;
        ws.id[i] = kIdMesh;
        ws.colour[i] = PackBgra(w0 * p0->b + w1 * p1->b + w2 * p2->b,
                                w0 * p0->g + w1 * p1->g + w2 * p2->g,
                                w0 * p0->r + w1 * p1->r + w2 * p2->r);
      }
    }
  }
  ws.ss_dirty.Union(dirty);
  ws.triangles_drawn += drawn;
}

void Renderer::Impl::RasteriseSphere(const SsView& v, const Eigen::Vector3d& c, double radius,
                                     const Eigen::Vector3f& rgb, std::uint16_t id) {
  const double dist = c.norm();
  if (c.z() - radius < v.near_m || dist <= radius * 1.0001) return;
  // Bounding box: project the bounding cube's corners, plus one pixel for the coverage ramp.
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p =
        c + radius * 1.02 * Eigen::Vector3d(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1);
    const Eigen::Vector2d q = v.Project(p);
    xmin = std::min(xmin, q.x());
    xmax = std::max(xmax, q.x());
    ymin = std::min(ymin, q.y());
    ymax = std::max(ymax, q.y());
  }
  const int x0 = std::max(0, static_cast<int>(std::floor(xmin)) - 1);
  const int x1 = std::min(v.w - 1, static_cast<int>(std::ceil(xmax)) + 1);
  const int y0 = std::max(0, static_cast<int>(std::floor(ymin)) - 1);
  const int y1 = std::min(v.h - 1, static_cast<int>(std::ceil(ymax)) + 1);
  if (x0 > x1 || y0 > y1) return;
  const double alpha = std::asin(radius / dist);  // angular radius of the silhouette
  const Eigen::Vector3d light_in_cam = v.r * light_in_world;
  const Eigen::Vector3d col = rgb.cast<double>() * 255.0;
  const double cc = c.squaredNorm() - radius * radius;
  Rect dirty;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector3d d((x - v.cx) / v.fx, (y - v.cy) / v.fy, 1.0);
      const double dd = d.squaredNorm();
      const double dc = d.dot(c);
      const double beta = std::atan2(d.cross(c).norm(), dc);  // angle between ray and centre
      // Signed distance to the silhouette in supersamples (approximate scale, exact zero).
      const double sd = (alpha - beta) * v.fx * std::sqrt(dd);
      const double cover = std::clamp(sd + 0.5, 0.0, 1.0);
      if (cover <= 0.0) continue;
      const double disc = dc * dc - dd * cc;
      double z;
      Eigen::Vector3d normal;
      if (disc > 0) {
        z = (dc - std::sqrt(disc)) / dd;  // d.z = 1, so the ray parameter is the depth
        normal = (z * d - c) / radius;
      } else {
        z = dc / dd;  // closest approach (edge ramp outside the silhouette)
        normal = (z * d - c).normalized();
      }
      const std::size_t i = static_cast<std::size_t>(y) * v.w + x;
      if (!(z < ws.depth[i])) continue;
      const double shade = options.ambient + options.diffuse * std::max(0.0, normal.dot(light_in_cam));
      ws.colour[i] = BlendOver(ws.colour[i], col[2] * shade, col[1] * shade, col[0] * shade, cover);
      if (cover >= 0.5) {
        ws.depth[i] = static_cast<float>(z);
        ws.id[i] = id;
      }
      dirty.Union(Rect{x, y, x, y});
    }
  }
  ws.ss_dirty.Union(dirty);
}

void Renderer::Impl::RasteriseQuad(const SsView& v, const Quad& q) {
  Eigen::Vector3d corners[4] = {q.origin + q.x0 * q.ex + q.y0 * q.ey,
                                q.origin + q.x1 * q.ex + q.y0 * q.ey,
                                q.origin + q.x1 * q.ex + q.y1 * q.ey,
                                q.origin + q.x0 * q.ex + q.y1 * q.ey};
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (const Eigen::Vector3d& p : corners) {
    if (p.z() < v.near_m) return;  // no clipping: quads crossing the near plane are skipped
    const Eigen::Vector2d s = v.Project(p);
    xmin = std::min(xmin, s.x());
    xmax = std::max(xmax, s.x());
    ymin = std::min(ymin, s.y());
    ymax = std::max(ymax, s.y());
  }
  const int x0 = std::max(0, static_cast<int>(std::ceil(xmin)));
  const int x1 = std::min(v.w - 1, static_cast<int>(std::floor(xmax)));
  const int y0 = std::max(0, static_cast<int>(std::ceil(ymin)));
  const int y1 = std::min(v.h - 1, static_cast<int>(std::floor(ymax)));
  if (x0 > x1 || y0 > y1) return;
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k(0, 0) = v.fx;
  k(1, 1) = v.fy;
  k(0, 2) = v.cx;
  k(1, 2) = v.cy;
  Eigen::Matrix3d m;
  m << q.ex, q.ey, q.origin;
  const Eigen::Matrix3d h = k * m;  // pattern (x, y, 1) -> supersample pixel (homogeneous)
  const double det = h.determinant();
  if (!(std::abs(det) > 1e-18)) return;  // seen edge-on
  const Eigen::Matrix3d hi = h.inverse();
  const bool front = q.ex.cross(q.ey).dot(q.origin) > 0;  // face normal -(ex x ey) towards camera
  Rect dirty;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const double w = hi(2, 0) * x + hi(2, 1) * y + hi(2, 2);
      const double px = (hi(0, 0) * x + hi(0, 1) * y + hi(0, 2)) / w;
      const double py = (hi(1, 0) * x + hi(1, 1) * y + hi(1, 2)) / w;
      if (px < q.x0 || px > q.x1 || py < q.y0 || py > q.y1) continue;
      const double z = q.origin.z() + px * q.ex.z() + py * q.ey.z();
      const std::size_t i = static_cast<std::size_t>(y) * v.w + x;
      if (!(z >= v.near_m && z < ws.depth[i])) continue;
      if (front) {
        double value = 1.0;
        if (q.pattern != nullptr) {
          // Footprint of the supersample in the pattern: the bounding box of the Jacobian's
          // parallelogram.
          const double dxdi = (hi(0, 0) - px * hi(2, 0)) / w, dxdj = (hi(0, 1) - px * hi(2, 1)) / w;
          const double dydi = (hi(1, 0) - py * hi(2, 0)) / w, dydj = (hi(1, 1) - py * hi(2, 1)) / w;
          const double hx = 0.5 * (std::abs(dxdi) + std::abs(dxdj));
          const double hy = 0.5 * (std::abs(dydi) + std::abs(dydj));
          value = q.pattern->BoxMean(px - hx, px + hx, py - hy, py + hy);
        }
        const double refl = kBlack + (kWhite - kBlack) * value;
        ws.colour[i] = PackBgra(refl * q.front_bgr[0], refl * q.front_bgr[1], refl * q.front_bgr[2]);
      } else {
        ws.colour[i] = PackBgra(q.back_bgr[0], q.back_bgr[1], q.back_bgr[2]);
      }
      ws.depth[i] = static_cast<float>(z);
      ws.id[i] = q.id;
      dirty.Union(Rect{x, y, x, y});
    }
  }
  ws.ss_dirty.Union(dirty);
}

void Renderer::Impl::Rasterise(const SsView& v, const Scene& scene) {
  for (const SceneMesh& mesh : scene.meshes) RasteriseMesh(v, mesh);
  const Eigen::Vector3d white_bgr(255.0, 255.0, 255.0);
  const Eigen::Vector3d back_bgr(70.0, 75.0, 80.0);
  for (std::size_t k = 0; k < scene.markers.size(); ++k) {
    const SceneMarker& m = scene.markers[k];
    const auto id = static_cast<std::uint16_t>(kIdFirstObject + k);
    if (m.style == MarkerStyle::kSphere) {
      const Eigen::Vector3d n = m.normal_in_world.normalized();
      const Eigen::Vector3d centre =
          m.position_in_world_m + n * (options.sphere_radius_m + options.sphere_gap_m);
      RasteriseSphere(v, v.r * centre + v.t, options.sphere_radius_m, m.colour_rgb, id);
    } else {
      TagFrame f;
      if (!MakeTagFrame(m, options.tag_offset_m, &f)) continue;
      const double half = 0.5 * options.tag_size_m + options.tag_border_m;
      Quad q;
      q.origin = v.r * f.centre + v.t;
      q.ex = v.r * f.ex;
      q.ey = v.r * f.ey;
      q.x0 = q.y0 = -half;
      q.x1 = q.y1 = half;
      q.pattern = TagPattern(m.tag_id);
      q.front_bgr = white_bgr * Shade(f.normal);
      q.back_bgr = back_bgr;
      q.id = id;
      RasteriseQuad(v, q);
    }
  }
  for (std::size_t b = 0; b < scene.boards.size(); ++b) {
    const SceneBoard& board = scene.boards[b];
    const BoardGeometry g = MakeBoardGeometry(board.spec);
    const std::unique_ptr<PlanarPattern> pattern = internal::MakeBoardPattern(board.spec);
    const Eigen::Matrix3d rwb = board.world_from_board.rotation.normalized().toRotationMatrix();
    const bool y_up = std::holds_alternative<AprilGridSpec>(board.spec);
    const Eigen::Vector3d ex_w = rwb.col(0);
    const Eigen::Vector3d ey_w = y_up ? Eigen::Vector3d(-rwb.col(1)) : Eigen::Vector3d(rwb.col(1));
    Quad q;
    q.origin = v.r * board.world_from_board.translation + v.t;
    q.ex = v.r * ex_w;
    q.ey = v.r * ey_w;
    q.x0 = g.x_min_m;
    q.x1 = g.x_max_m;
    q.y0 = g.y_min_m;
    q.y1 = g.y_max_m;
    q.pattern = pattern.get();
    q.front_bgr = white_bgr * Shade(-ex_w.cross(ey_w));
    q.back_bgr = back_bgr;
    q.id = static_cast<std::uint16_t>(kIdFirstObject + scene.markers.size() + b);
    RasteriseQuad(v, q);
  }
}

std::vector<PointTruth> Renderer::Impl::Truth(const SsView& v, const Scene& scene) const {
  const CameraData& cam = *v.cam;
  const Camera& camera = cam.rig_camera.camera;
  std::vector<PointTruth> out;
  auto in_image = [&](const Eigen::Vector2d& p) {
    return p.allFinite() && p.x() >= -0.5 && p.y() >= -0.5 && p.x() <= cam.out_w - 0.5 &&
           p.y() <= cam.out_h - 0.5;
  };
  // What the z-buffer sees along the ray of a camera-frame point.
  auto seen = [&](const Eigen::Vector3d& xc) -> std::uint16_t {
    if (xc.z() < v.near_m) return kIdNone;
    const Eigen::Vector2d s = v.Project(xc);
    const long x = std::lround(s.x()), y = std::lround(s.y());
    if (x < 0 || y < 0 || x >= v.w || y >= v.h) return kIdNone;
    return ws.id[static_cast<std::size_t>(y) * v.w + x];
  };
  auto project = [&](const Eigen::Vector3d& xw, PointTruth* t) {
    t->point_in_world_m = xw;
    const auto p = camera.Project(v.r * xw + v.t);
    if (p) t->pixel = *p;
  };
  for (std::size_t k = 0; k < scene.markers.size(); ++k) {
    const SceneMarker& m = scene.markers[k];
    const auto id = static_cast<std::uint16_t>(kIdFirstObject + k);
    if (m.style == MarkerStyle::kSphere) {
      const Eigen::Vector3d centre = m.position_in_world_m + m.normal_in_world.normalized() *
                                         (options.sphere_radius_m + options.sphere_gap_m);
      PointTruth t;
      t.target = m.name;
      t.point_index = 0;
      project(centre, &t);
      t.visible = in_image(t.pixel) && seen(v.r * centre + v.t) == id;
      out.push_back(t);
      continue;
    }
    TagFrame f;
    MakeTagFrame(m, options.tag_offset_m, &f);
    const double half = 0.5 * options.tag_size_m;
    const Eigen::Vector3d centre_c = v.r * f.centre + v.t;
    bool visible = f.normal.dot(cam.centre_in_world - f.centre) > 0;
    for (int a = -2; a <= 2 && visible; ++a) {
      for (int b = -2; b <= 2 && visible; ++b) {
        const Eigen::Vector3d p = f.centre + half * 0.5 * (a * f.ex + b * f.ey);
        visible = seen(v.r * p + v.t) == id;
      }
    }
    static const int kCorner[4][2] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
    PointTruth t;
    t.target = m.name;
    project(f.centre, &t);
    std::vector<PointTruth> pts = {t};
    for (int c = 0; c < 4; ++c) {
      PointTruth tc;
      tc.target = m.name;
      tc.point_index = c + 1;
      project(f.centre + half * (kCorner[c][0] * f.ex + kCorner[c][1] * f.ey), &tc);
      visible = visible && in_image(tc.pixel);
      pts.push_back(tc);
    }
    visible = visible && in_image(t.pixel) && centre_c.z() > 0;
    for (PointTruth& p : pts) {
      p.visible = visible;
      out.push_back(p);
    }
  }
  for (std::size_t b = 0; b < scene.boards.size(); ++b) {
    const SceneBoard& board = scene.boards[b];
    const auto id = static_cast<std::uint16_t>(kIdFirstObject + scene.markers.size() + b);
    const BoardGeometry g = MakeBoardGeometry(board.spec);
    const Eigen::Matrix3d rwb = board.world_from_board.rotation.normalized().toRotationMatrix();
    const Eigen::Vector3d normal = std::holds_alternative<AprilGridSpec>(board.spec)
                                       ? Eigen::Vector3d(rwb.col(2))
                                       : Eigen::Vector3d(-rwb.col(2));
    const bool facing = normal.dot(cam.centre_in_world - board.world_from_board.translation) > 0;
    for (int k = 0; k < g.points_in_board_m.cols(); ++k) {
      PointTruth t;
      t.target = board.name;
      t.point_index = g.point_ids[static_cast<std::size_t>(k)];
      const Eigen::Vector3d xw = board.world_from_board * Eigen::Vector3d(g.points_in_board_m.col(k));
      project(xw, &t);
      t.visible = facing && in_image(t.pixel) && seen(v.r * xw + v.t) == id;
      out.push_back(t);
    }
  }
  return out;
}

void Renderer::Impl::DownsampleAccumulate(float weight) {
  if (ws.ss_dirty.empty()) return;
  const int s = options.supersampling;
  const Rect d{ws.ss_dirty.x0 / s, ws.ss_dirty.y0 / s, ws.ss_dirty.x1 / s, ws.ss_dirty.y1 / s};
  const float norm = weight / static_cast<float>(s * s);
  for (int py = d.y0; py <= d.y1; ++py) {
    for (int px = d.x0; px <= d.x1; ++px) {
      float b = 0, g = 0, r = 0, a = 0;
      for (int j = 0; j < s; ++j) {
        const std::uint32_t* row = &ws.colour[static_cast<std::size_t>(py * s + j) * ws.ss_w + px * s];
        for (int i = 0; i < s; ++i) {
          const std::uint32_t c = row[i];
          b += static_cast<float>(c & 255);
          g += static_cast<float>((c >> 8) & 255);
          r += static_cast<float>((c >> 16) & 255);
          a += static_cast<float>(c >> 24);
        }
      }
      float* f = &ws.fg[(static_cast<std::size_t>(py) * ws.pin_w + px) * 4];
      f[0] += norm * b;
      f[1] += norm * g;
      f[2] += norm * r;
      f[3] += norm * a * (1.0f / 255.0f);
    }
  }
  ws.fg_dirty.Union(d);
}

void Renderer::Impl::PrepareFootprints(const std::vector<double>& ux,
                                       const std::vector<double>& uy, CameraData* cam) const {
  const int w = cam->out_w, h = cam->out_h;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  cam->foot_a.assign(n, 0.f);
  cam->foot_b.assign(n, 0.f);
  cam->foot_c.assign(n, 0.f);
  cam->foot_rx.assign(n, 0);
  cam->foot_ry.assign(n, 0);
  const double s2 = options.optical_blur_sigma_px * options.optical_blur_sigma_px;
  // d(pinhole)/d(output) by central differences (one-sided at the border or next to a pixel
  // without a ray).
  auto derivative = [&](const std::vector<double>& f, int x, int y, int dx, int dy) {
    const auto at = [&](int xx, int yy) {
      if (xx < 0 || yy < 0 || xx >= w || yy >= h) return std::nan("");
      return f[static_cast<std::size_t>(yy) * w + xx];
    };
    const double centre = at(x, y), plus = at(x + dx, y + dy), minus = at(x - dx, y - dy);
    if (!std::isnan(plus) && !std::isnan(minus)) return 0.5 * (plus - minus);
    if (!std::isnan(plus)) return plus - centre;
    if (!std::isnan(minus)) return centre - minus;
    return std::nan("");  // an isolated pixel: B-spline weights (without the pre-blur)
  };
  int max_radius = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (std::isnan(ux[i])) continue;
      Eigen::Matrix2d j;
      j << derivative(ux, x, y, 1, 0), derivative(ux, x, y, 0, 1), derivative(uy, x, y, 1, 0),
          derivative(uy, x, y, 0, 1);
      const Eigen::Matrix2d cov = s2 * j * j.transpose();
      const double det = cov.determinant();
      if (!(det > 1e-12) || !cov.allFinite()) continue;  // radius 0: B-spline weights
      const Eigen::Matrix2d inv = cov.inverse();
      cam->foot_a[i] = static_cast<float>(inv(0, 0));
      cam->foot_b[i] = static_cast<float>(inv(0, 1));
      cam->foot_c[i] = static_cast<float>(inv(1, 1));
      // 3 sigma of the footprint's extent along x and y.
      const int rx = std::min(20, static_cast<int>(std::ceil(3.0 * std::sqrt(cov(0, 0)))));
      const int ry = std::min(20, static_cast<int>(std::ceil(3.0 * std::sqrt(cov(1, 1)))));
      cam->foot_rx[i] = static_cast<std::uint8_t>(rx);
      cam->foot_ry[i] = static_cast<std::uint8_t>(ry);
      max_radius = std::max({max_radius, rx, ry});
    }
  }
  cam->foot_max_radius = max_radius;
}

void Renderer::Impl::Composite(const CameraData& cam) {
  const bool footprints = !cam.foot_a.empty();
  const int br = footprints ? 0 : static_cast<int>(blur_kernel.size() / 2);
  if (br > 0 && !ws.fg_dirty.empty()) {
    Rect& d = ws.fg_dirty;
    d = Rect{std::max(0, d.x0 - br), std::max(0, d.y0 - br), std::min(ws.pin_w - 1, d.x1 + br),
             std::min(ws.pin_h - 1, d.y1 + br)};
    BlurRect(&ws.fg, ws.pin_w, ws.pin_h, 4, d, blur_kernel, &blur_tmp);
  }
  const std::size_t n = static_cast<std::size_t>(cam.out_w) * cam.out_h;
  ws.out.resize(3 * n);
  const Rect& d = ws.fg_dirty;
  const float margin = footprints ? static_cast<float>(cam.foot_max_radius + 1) : 2.0f;
  const int sat_w = d.x1 - d.x0 + 2;
  if (footprints && !d.empty()) {
    const int sat_h = d.y1 - d.y0 + 2;
    ws.covered_sat.assign(static_cast<std::size_t>(sat_w) * sat_h, 0);
    for (int yy = d.y0; yy <= d.y1; ++yy) {
      std::int32_t row_sum = 0;
      const float* row = &ws.fg[(static_cast<std::size_t>(yy) * ws.pin_w) * 4];
      std::int32_t* sat = &ws.covered_sat[static_cast<std::size_t>(yy - d.y0 + 1) * sat_w];
      const std::int32_t* above = sat - sat_w;
      for (int xx = d.x0; xx <= d.x1; ++xx) {
        row_sum += row[4 * xx + 3] > 0.f ? 1 : 0;
        sat[xx - d.x0 + 1] = above[xx - d.x0 + 1] + row_sum;
      }
    }
  }
  // Foreground pixels in [x0, x1] x [y0, y1] (pinhole pixels), from the table.
  const auto covered = [&](int x0, int x1, int y0, int y1) {
    x0 = std::max(x0, d.x0) - d.x0;
    x1 = std::min(x1, d.x1) - d.x0 + 1;
    y0 = std::max(y0, d.y0) - d.y0;
    y1 = std::min(y1, d.y1) - d.y0 + 1;
    if (x0 >= x1 || y0 >= y1) return 0;
    const auto at = [&](int x, int y) { return ws.covered_sat[static_cast<std::size_t>(y) * sat_w + x]; };
    return at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
  };
  const float fx0 = d.x0 - margin, fx1 = d.x1 + margin - 1.0f, fy0 = d.y0 - margin,
              fy1 = d.y1 + margin - 1.0f;
  const bool any = !d.empty();
  for (std::size_t i = 0; i < n; ++i) {
    const float u = cam.map_x[i], v = cam.map_y[i];
    float* o = &ws.out[3 * i];
    const float* bg = &cam.background[3 * i];
    if (std::isnan(u)) {
      o[0] = o[1] = o[2] = 0.f;
      continue;
    }
    if (!any || u <= fx0 || u >= fx1 + 1.0f || v <= fy0 || v >= fy1 + 1.0f) {
      o[0] = bg[0];
      o[1] = bg[1];
      o[2] = bg[2];
      continue;
    }
    if (footprints && cam.foot_rx[i] > 0) {
      // Gaussian footprint (kFootprintMinSigma) over 3 sigma along x and y.
      const int kx = static_cast<int>(std::lround(u)), ky = static_cast<int>(std::lround(v));
      const int rx = cam.foot_rx[i], ry = cam.foot_ry[i];
      const float a = cam.foot_a[i], b = cam.foot_b[i], c = cam.foot_c[i];
      const int x0 = std::max(0, kx - rx), x1 = std::min(ws.pin_w - 1, kx + rx);
      const int y0 = std::max(0, ky - ry), y1 = std::min(ws.pin_h - 1, ky + ry);
      if (covered(x0, x1, y0, y1) == 0) {  // no foreground under the footprint
        o[0] = bg[0];
        o[1] = bg[1];
        o[2] = bg[2];
        continue;
      }
      // Weights along a row by recurrence (two exponentials per row): for dx -> dx + 1 the
      // weight is multiplied by r = exp(-a dx - a / 2 - b dy), and r by g = exp(-a).
      const float g = std::exp(-a);
      float sw = 0, mx = 0, my = 0;
      float s0[4] = {0, 0, 0, 0}, sx[4] = {0, 0, 0, 0}, sy[4] = {0, 0, 0, 0};
      const float dx0 = x0 - u;
      for (int yy = y0; yy <= y1; ++yy) {
        const float dy = yy - v;
        float wgt = std::exp(-0.5f * (a * dx0 * dx0 + 2.0f * b * dx0 * dy + c * dy * dy));
        float r = std::exp(-a * dx0 - 0.5f * a - b * dy);
        const float* p = &ws.fg[(static_cast<std::size_t>(yy) * ws.pin_w + x0) * 4];
        float dx = dx0;
        for (int xx = x0; xx <= x1; ++xx, p += 4, dx += 1.0f) {
          sw += wgt;
          mx += wgt * dx;
          my += wgt * dy;
          for (int k = 0; k < 4; ++k) {
            const float wp = wgt * p[k];
            s0[k] += wp;
            sx[k] += dx * wp;
            sy[k] += dy * wp;
          }
          wgt *= r;
          r *= g;
        }
      }
      // Centroid onto the ray: weights w (1 + b^T d), b = -M^-1 m with the second moments M
      // taken as sw times the footprint's covariance (the inverse of [a b; b c]).
      float o4[4] = {0, 0, 0, 0};
      if (sw > 0) {
        const float bx = -(a * mx + b * my) / sw, by = -(b * mx + c * my) / sw;
        const float norm = 1.0f / (sw + bx * mx + by * my);
        for (int k = 0; k < 4; ++k) o4[k] = (s0[k] + bx * sx[k] + by * sy[k]) * norm;
      }
      const float kk = 1.0f - o4[3];
      o[0] = o4[0] + kk * bg[0];
      o[1] = o4[1] + kk * bg[1];
      o[2] = o4[2] + kk * bg[2];
      continue;
    }
    // Quadratic B-spline weights (see kResampleVariance).
    const int kx = static_cast<int>(std::lround(u)), ky = static_cast<int>(std::lround(v));
    const float tx = u - kx, ty = v - ky;
    const float wx[3] = {0.5f * (0.5f - tx) * (0.5f - tx), 0.75f - tx * tx, 0.5f * (0.5f + tx) * (0.5f + tx)};
    const float wy[3] = {0.5f * (0.5f - ty) * (0.5f - ty), 0.75f - ty * ty, 0.5f * (0.5f + ty) * (0.5f + ty)};
    float s[4] = {0, 0, 0, 0};
    for (int j = 0; j < 3; ++j) {
      const float* row = &ws.fg[(static_cast<std::size_t>(ky - 1 + j) * ws.pin_w + (kx - 1)) * 4];
      for (int i = 0; i < 3; ++i) {
        const float w = wx[i] * wy[j];
        for (int k = 0; k < 4; ++k) s[k] += w * row[4 * i + k];
      }
    }
    const float k = 1.0f - s[3];
    o[0] = s[0] + k * bg[0];
    o[1] = s[1] + k * bg[1];
    o[2] = s[2] + k * bg[2];
  }
}

// ---------------------------------------------------------------------------------------------

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::~Renderer() = default;

std::unique_ptr<Renderer> Renderer::Create(const RenderOptions& options, const CameraRig& rig) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("", "render options", why);
  if (rig.cameras.empty()) ThrowInputError("", "camera rig", "needs at least one camera (got 0)");
  for (const RigCamera& c : rig.cameras) {
    const std::string cw = c.camera.Validate();
    if (!cw.empty()) ThrowInputError("", "camera '" + c.name + "'", cw);
    if (!c.cam_from_world.rotation.coeffs().allFinite() ||
        !c.cam_from_world.translation.allFinite() ||
        std::abs(c.cam_from_world.rotation.norm() - 1.0) > 1e-6) {
      ThrowInputError("", "camera '" + c.name + "'",
                      "cam_from_world must be finite with a unit quaternion");
    }
    if (static_cast<long>(c.camera.width_px()) * c.camera.height_px() > 50'000'000L) {
      ThrowInputError("", "camera '" + c.name + "'", "image larger than 50 megapixels");
    }
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->rig = rig;
  impl->light_in_world = options.light_direction_in_world.normalized();
  impl->blur_kernel = PreBlurKernel(options.optical_blur_sigma_px);
  impl->background_blur_kernel = GaussianKernel(options.optical_blur_sigma_px);
  for (const RigCamera& c : rig.cameras) impl->PrepareCamera(c);
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

int Renderer::num_cameras() const { return static_cast<int>(impl_->cameras.size()); }
const CameraRig& Renderer::rig() const { return impl_->rig; }
const RenderOptions& Renderer::options() const { return impl_->options; }

RenderedFrame Renderer::Render(int camera_index, const Scene& scene, std::uint64_t frame_key) {
  return RenderBlurred(camera_index, std::vector<Scene>{scene}, frame_key, 0);
}

RenderedFrame Renderer::RenderBlurred(int camera_index, const std::vector<Scene>& time_samples,
                                      std::uint64_t frame_key, int truth_sample) {
  Impl& m = *impl_;
  if (camera_index < 0 || camera_index >= num_cameras()) {
    ThrowInputError("", "render", "camera index " + std::to_string(camera_index) +
                                      " out of range 0.." + std::to_string(num_cameras() - 1));
  }
  if (time_samples.empty()) ThrowInputError("", "render", "needs at least one scene");
  const int ns = static_cast<int>(time_samples.size());
  if (truth_sample < 0) truth_sample = ns / 2;
  if (truth_sample >= ns) {
    ThrowInputError("", "render", "truth_sample " + std::to_string(truth_sample) +
                                      " out of range (" + std::to_string(ns) + " scenes)");
  }
  for (const Scene& s : time_samples) m.ValidateScene(s);
  const auto t0 = std::chrono::steady_clock::now();
  const SsView v = m.MakeView(camera_index);
  m.ws.ClearFg();
  m.ws.triangles_drawn = 0;
  RenderedFrame out;
  for (int k = 0; k < ns; ++k) {
    m.ws.ClearSs();
    m.Rasterise(v, time_samples[static_cast<std::size_t>(k)]);
    if (k == truth_sample) out.truth = m.Truth(v, time_samples[static_cast<std::size_t>(k)]);
    m.DownsampleAccumulate(1.0f / static_cast<float>(ns));
  }
  const auto t1 = std::chrono::steady_clock::now();
  const CameraData& cam = m.cameras[static_cast<std::size_t>(camera_index)];
  m.Composite(cam);
  const auto t2 = std::chrono::steady_clock::now();
  const std::uint64_t key = Hash64(static_cast<std::uint64_t>(camera_index) ^ Hash64(frame_key));
  ApplyImageEffects(m.options.effects, key, m.ws.out, cam.out_w, cam.out_h, &out.image);
  const auto t3 = std::chrono::steady_clock::now();
  out.summary.num_triangles_drawn = m.ws.triangles_drawn / ns;
  for (const PointTruth& p : out.truth) {
    if (p.point_index == 0 && p.visible) ++out.summary.num_visible_markers;
  }
  out.summary.rasterise_ms = Ms(t0, t1);
  out.summary.composite_ms = Ms(t1, t2);
  out.summary.effects_ms = Ms(t2, t3);
  return out;
}

std::vector<PointTruth> Renderer::ComputeTruth(int camera_index, const Scene& scene) {
  Impl& m = *impl_;
  if (camera_index < 0 || camera_index >= num_cameras()) {
    ThrowInputError("", "render", "camera index " + std::to_string(camera_index) + " out of range");
  }
  m.ValidateScene(scene);
  const SsView v = m.MakeView(camera_index);
  m.ws.ClearSs();
  m.Rasterise(v, scene);
  return m.Truth(v, scene);
}

}  // namespace meshsteer::render
