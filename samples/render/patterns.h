// Internal to the renderer: planar patterns with exact box-filtered lookups.
//
// A pattern lives in a "pattern frame": x right, y down as seen from its printed face, metres.
// BoxMean returns the mean reflectance factor (0 = black ink, 1 = white paper) over an
// axis-aligned box, exactly for piecewise-constant textures (summed-area tables interpolated
// bilinearly integrate a piecewise-constant texture exactly over any real-valued box).
#ifndef MESHSTEER_SAMPLES_RENDER_PATTERNS_H_
#define MESHSTEER_SAMPLES_RENDER_PATTERNS_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "samples/render/boards.h"

namespace meshsteer::render::internal {

// Grey texture, texel (i, j) (column i, row j) covers [i, i+1] x [j, j+1] in texel units.
class BoxTexture {
 public:
  BoxTexture() = default;
  // values: width x height, row-major, in [0, 1]. outside_value: the texture beyond its grid.
  BoxTexture(int width, int height, const std::vector<float>& values, double outside_value);
  int width() const { return width_; }
  int height() const { return height_; }
  // Mean over [u0, u1] x [v0, v1] (texel units; u0 <= u1, v0 <= v1).
  double BoxMean(double u0, double u1, double v0, double v1) const;
  // Integral over the box of the texture clipped to its grid, and the clipped area.
  void ClippedIntegral(double u0, double u1, double v0, double v1, double* integral,
                       double* area) const;

 private:
  double Sat(double u, double v) const;  // integral over [0, u] x [0, v], u, v inside the grid
  int width_ = 0;
  int height_ = 0;
  std::vector<double> sat_;  // (width + 1) x (height + 1)
  double outside_value_ = 1.0;
};

class PlanarPattern {
 public:
  virtual ~PlanarPattern() = default;
  virtual double BoxMean(double x0, double x1, double y0, double y1) const = 0;
};

// One texture placed with its texel corner (0, 0) at (origin_x_m, origin_y_m).
class TexturePattern : public PlanarPattern {
 public:
  TexturePattern(BoxTexture texture, double texels_per_m, double origin_x_m, double origin_y_m)
      : texture_(std::move(texture)), scale_(texels_per_m), ox_(origin_x_m), oy_(origin_y_m) {}
  double BoxMean(double x0, double x1, double y0, double y1) const override;

 private:
  BoxTexture texture_;
  double scale_, ox_, oy_;
};

// A grid of equal square tiles on white: tile (r, c) (row r downwards) covers
// [ox + c pitch, ox + c pitch + size] x [oy + r pitch, oy + r pitch + size].
class TileGridPattern : public PlanarPattern {
 public:
  TileGridPattern(std::vector<BoxTexture> tiles, int rows, int cols, double tile_m,
                  double pitch_m, double origin_x_m, double origin_y_m);
  double BoxMean(double x0, double x1, double y0, double y1) const override;

 private:
  std::vector<BoxTexture> tiles_;  // row-major
  int rows_, cols_;
  double tile_m_, pitch_m_, ox_, oy_;
};

// tag36h11 cells (see renderer.h Tag36h11Cells) as a texture, 1 texel per cell, white outside.
BoxTexture Tag36h11Texture(int id);
// The printed pattern of a board, in its pattern frame (boards.h).
std::unique_ptr<PlanarPattern> MakeBoardPattern(const BoardSpec& spec);

}  // namespace meshsteer::render::internal

#endif  // MESHSTEER_SAMPLES_RENDER_PATTERNS_H_
