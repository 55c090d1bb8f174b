// Camera imperfections applied to rendered images, and capture timestamps with jitter and
// dropped frames. Everything random is seeded from the options, and noise is keyed by
// (seed, camera, frame), so that a frame's bytes do not depend on the order of rendering.
#ifndef MESHSTEER_SAMPLES_RENDER_EFFECTS_H_
#define MESHSTEER_SAMPLES_RENDER_EFFECTS_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "samples/render/image.h"

namespace meshsteer::render {

// Applied in this order, on the linear 8-bit scale (digital numbers, DN, 0..255; no gamma):
//   value = exposure_gain * white_balance[channel] * value
//   value += N(0, read_noise_std_dn^2 + shot_noise_dn * value)   (Gaussian approximation of
//            Poisson shot noise: shot_noise_dn = DN per photo-electron)
//   value = round(clamp(value, 0, 255))
//   JPEG encode + decode at jpeg_quality (simulates an MJPEG webcam) if jpeg_quality > 0.
struct ImageEffectsOptions {
  double exposure_gain = 1.0;
  Eigen::Vector3d white_balance_rgb = Eigen::Vector3d::Ones();  // per-channel gains R G B
  double read_noise_std_dn = 0.0;
  double shot_noise_dn = 0.0;
  int jpeg_quality = 0;  // 0 = no compression, else 1..100
  std::uint64_t seed = 1;

  std::string Check() const;  // empty if valid, else what is wrong
  bool IsIdentity() const;
};

// Applies the effects to a float BGR image (width * height * 3 values, DN) and writes the
// quantised result into `out` (resized). `key` selects the noise stream (e.g. camera and frame).
void ApplyImageEffects(const ImageEffectsOptions& options, std::uint64_t key,
                       const std::vector<float>& bgr_dn, int width, int height, Image8* out);
// The same on an 8-bit BGR image in place.
void ApplyImageEffects(const ImageEffectsOptions& options, std::uint64_t key, Image8* image);

// JPEG round trip (cv::imencode / imdecode), quality 1..100.
Image8 JpegRoundTrip(const Image8& image, int quality);

// Capture times of a webcam stream.
struct FrameTimingOptions {
  double fps = 30.0;
  double start_time_s = 0.0;
  // Standard deviation of the capture time around the nominal start_time + i / fps. Must be
  // < 0.25 / fps; values are clamped to +-0.49 / fps so that timestamps stay increasing.
  double jitter_std_s = 0.0;
  double drop_probability = 0.0;  // chance that a frame is lost (not written), [0, 1)
  std::uint64_t seed = 1;

  std::string Check() const;
};

struct FrameTime {
  int nominal_index = 0;        // i: the frame's slot in the ideal stream
  double nominal_time_s = 0.0;  // start_time_s + i / fps
  double timestamp_s = 0.0;     // the capture time: render the scene at this time
  bool dropped = false;         // lost frames are not rendered or written
};

// num_frames nominal slots (dropped ones included, flagged). Throws InputError on bad options.
std::vector<FrameTime> GenerateFrameTimes(const FrameTimingOptions& options, int num_frames);

}  // namespace meshsteer::render

#endif  // MESHSTEER_SAMPLES_RENDER_EFFECTS_H_
