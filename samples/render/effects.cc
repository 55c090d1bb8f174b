#include "samples/render/effects.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/error.h"

namespace meshsteer::render {
namespace {

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

double Uniform01(std::uint64_t* state) {
  *state = SplitMix64(*state);
  return ((*state >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

double Gaussian(std::uint64_t* state) {
  const double u1 = Uniform01(state), u2 = Uniform01(state);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// 2^16 standard normal values from a fixed generator (platform independent). Per-pixel noise
// picks entries by a hash of (key, pixel, channel): fast, deterministic and independent of the
// order in which frames are rendered.
constexpr int kTableBits = 16;
const std::vector<float>& GaussianTable() {
  static const std::vector<float> table = [] {
    std::vector<float> t(1u << kTableBits);
    std::uint64_t state = 0x5EEDULL;
    double sum = 0, sum2 = 0;
    for (float& v : t) {
      v = static_cast<float>(Gaussian(&state));
      sum += v;
      sum2 += static_cast<double>(v) * v;
    }
    // Exactly zero mean and unit variance.
    const double mean = sum / t.size();
    const double sd = std::sqrt(sum2 / t.size() - mean * mean);
    for (float& v : t) v = static_cast<float>((v - mean) / sd);
    return t;
  }();
  return table;
}

bool FiniteNonNegative(double v) { return std::isfinite(v) && v >= 0; }

std::string Join(const std::ostringstream& why) {
  std::string s = why.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

}  // namespace

std::string ImageEffectsOptions::Check() const {
  std::ostringstream why;
  if (!(std::isfinite(exposure_gain) && exposure_gain > 0)) {
    why << "exposure_gain must be positive (got " << exposure_gain << "); ";
  }
  if (!white_balance_rgb.allFinite() || (white_balance_rgb.array() <= 0).any()) {
    why << "white_balance_rgb gains must be positive; ";
  }
  if (!FiniteNonNegative(read_noise_std_dn)) {
    why << "read_noise_std_dn must be >= 0 (got " << read_noise_std_dn << "); ";
  }
  if (!FiniteNonNegative(shot_noise_dn)) {
    why << "shot_noise_dn must be >= 0 (got " << shot_noise_dn << "); ";
  }
  if (jpeg_quality < 0 || jpeg_quality > 100) {
    why << "jpeg_quality must be 0 (off) or 1..100 (got " << jpeg_quality << "); ";
  }
  return Join(why);
}

bool ImageEffectsOptions::IsIdentity() const {
  return exposure_gain == 1.0 && (white_balance_rgb.array() == 1.0).all() &&
         read_noise_std_dn == 0.0 && shot_noise_dn == 0.0 && jpeg_quality == 0;
}

Image8 JpegRoundTrip(const Image8& image, int quality) {
  MESHSTEER_CHECK(quality >= 1 && quality <= 100) << quality;
  const cv::Mat mat(image.height, image.width, image.channels == 3 ? CV_8UC3 : CV_8UC1,
                    const_cast<std::uint8_t*>(image.data.data()));
  std::vector<std::uint8_t> bytes;
  cv::imencode(".jpg", mat, bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
  const cv::Mat decoded =
      cv::imdecode(bytes, image.channels == 3 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  MESHSTEER_CHECK(decoded.rows == image.height && decoded.cols == image.width &&
                  decoded.isContinuous());
  Image8 out(image.width, image.height, image.channels);
  std::copy(decoded.data, decoded.data + out.data.size(), out.data.begin());
  return out;
}

void ApplyImageEffects(const ImageEffectsOptions& options, std::uint64_t key,
                       const std::vector<float>& bgr_dn, int width, int height, Image8* out) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("", "image effects", why);
  const std::size_t n = static_cast<std::size_t>(width) * height;
  MESHSTEER_CHECK(bgr_dn.size() == 3 * n);
  if (out->width != width || out->height != height || out->channels != 3) {
    *out = Image8(width, height, 3);
  }
  const std::array<float, 3> gain = {
      static_cast<float>(options.exposure_gain * options.white_balance_rgb[2]),
      static_cast<float>(options.exposure_gain * options.white_balance_rgb[1]),
      static_cast<float>(options.exposure_gain * options.white_balance_rgb[0])};
  const float read_var = static_cast<float>(options.read_noise_std_dn * options.read_noise_std_dn);
  const float shot = static_cast<float>(options.shot_noise_dn);
  const bool noise = read_var > 0 || shot > 0;
  const std::vector<float>& table = GaussianTable();
  const std::uint64_t stream = SplitMix64(options.seed ^ SplitMix64(key));
  std::uint8_t* dst = out->data.data();
  for (std::size_t i = 0; i < 3 * n; ++i) {
    float v = bgr_dn[i] * gain[i % 3];
    if (noise) {
      const float var = read_var + shot * std::max(v, 0.0f);
      const std::uint64_t h = SplitMix64(stream + i);
      v += std::sqrt(var) * table[h >> (64 - kTableBits)];
    }
    v = std::min(std::max(v, 0.0f), 255.0f);
    dst[i] = static_cast<std::uint8_t>(v + 0.5f);
  }
  if (options.jpeg_quality > 0) *out = JpegRoundTrip(*out, options.jpeg_quality);
}

void ApplyImageEffects(const ImageEffectsOptions& options, std::uint64_t key, Image8* image) {
  MESHSTEER_CHECK(image->channels == 3);
  std::vector<float> f(image->data.begin(), image->data.end());
  ApplyImageEffects(options, key, f, image->width, image->height, image);
}

std::string FrameTimingOptions::Check() const {
  std::ostringstream why;
  if (!(std::isfinite(fps) && fps > 0 && fps <= 10000)) why << "fps must be in (0, 10000] (got " << fps << "); ";
  if (!std::isfinite(start_time_s)) why << "start_time_s must be finite; ";
  if (!(std::isfinite(jitter_std_s) && jitter_std_s >= 0 &&
        (!(fps > 0) || jitter_std_s < 0.25 / fps))) {
    why << "jitter_std_s must be in [0, 0.25 / fps) (got " << jitter_std_s << "); ";
  }
  if (!(std::isfinite(drop_probability) && drop_probability >= 0 && drop_probability < 1)) {
    why << "drop_probability must be in [0, 1) (got " << drop_probability << "); ";
  }
  return Join(why);
}

std::vector<FrameTime> GenerateFrameTimes(const FrameTimingOptions& options, int num_frames) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("", "frame timing", why);
  if (num_frames < 0) ThrowInputError("", "frame timing", "num_frames must be >= 0");
  std::vector<FrameTime> out(static_cast<std::size_t>(num_frames));
  std::uint64_t state = SplitMix64(options.seed ^ 0x7157A3E5ULL);
  const double period = 1.0 / options.fps;
  for (int i = 0; i < num_frames; ++i) {
    FrameTime& f = out[static_cast<std::size_t>(i)];
    f.nominal_index = i;
    f.nominal_time_s = options.start_time_s + i * period;
    const double jitter = std::clamp(options.jitter_std_s * Gaussian(&state), -0.49 * period,
                                     0.49 * period);
    f.timestamp_s = f.nominal_time_s + jitter;
    f.dropped = Uniform01(&state) < options.drop_probability;
  }
  return out;
}

}  // namespace meshsteer::render
