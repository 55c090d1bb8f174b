// Sub-pixel refinement of a quadrilateral's corners from its four straight edges.
//
// Method, per side (corner i to corner i + 1):
//  1. Intensity profiles across the side: every `sample_step_px` along the side (staying
//     `corner_margin_px` away from the corners), the bilinearly interpolated grey image is
//     sampled every 0.25 px along the side's normal over [-a, b] (inside, outside), with
//     a, b = min(window_px, half the width of the tag's border cell).
//  2. The step location of each profile by the integral (first-moment) method: for a step
//     from level D (at -a) to level L (at b) at position e, the integral of the profile is
//     D (e + a) + L (b - e), so e = (integral - D a - L b) / (D - L). Exact for any
//     symmetric blur that has settled within the window, and unbiased by pixel phase (unlike
//     a thresholded crossing). Profiles with contrast |L - D| < min_contrast_dn, or with the
//     polarity opposite to the side's majority, are dropped.
//  2b. (model_inner_edges, off by default; model_rounds rounds after the integral ones have
//     converged, on bands >= model_min_band_px wide whose inner edge lies within 2.5 px of the
//     integral window, i.e. small or steeply tilted tags) The
//     integral method assumes one step in the window. But the band is one cell wide, and where
//     a white data cell lies next to it, the blurred inner edge of the band lifts the inside
//     of the profile and moves the estimate outwards (up to ~0.17 px on steep, small tags). So
//     the profile is taken from half a cell beyond the inner edge and fitted by least squares
//     (Levenberg-Marquardt) to  A + B Phi((x - e) / s) + C Phi((x - e - d) / s), Phi the
//     normal CDF, d the inner edge's offset along the normal from the current quad's
//     homography (fit space), A, B, C, e and the blur s free; C ~ 0 next to black cells.
//     On clean renders the worst corner goes from 0.171 to 0.070 px (docs/synthetic-world.md),
//     but the refinement takes ~3 times as long (detect_benchmark BM_Tracking/2 against /1),
//     which live tracking cannot afford; hence off by default.
//  3. A straight line through the edge points by weighted total least squares (weights =
//     contrast), with outliers beyond max(outlier_sigmas * 1.4826 * MAD, 0.05 px) removed and
//     the line refitted (3 rounds).
//  4. Corner i = the intersection of sides i - 1 and i. Steps 1-4 repeat, the profiles
//     centred on the previous round's lines, until the corners move less than convergence_px
//     (a narrow window shrinks an off-centre step towards the window centre, so re-centring
//     matters on small or steeply tilted tags).
// The first round (coarse_search) instead takes the strongest step of the side's polarity
// within about one border cell (parabolic peak of the derivative): libapriltag's corners
// (decimated quads) can be several pixels off on steep tilts, beyond the fine window.
// With a camera, edge points are undistorted (Camera::Unproject) before the line fit, lines
// are fitted and intersected in normalised coordinates, and the corners projected back: the
// sides of a tag are straight only in the undistorted image (radial distortion bends a 100 px
// side by up to ~0.7 px at k1 = -0.28 near the image corners).
#ifndef MESHSTEER_VISION_DETECT_EDGE_REFINE_H_
#define MESHSTEER_VISION_DETECT_EDGE_REFINE_H_

#include <Eigen/Core>
#include <array>
#include <string>

#include "core/camera.h"

namespace meshsteer::detect {

struct EdgeRefineOptions {
  double window_px = 3.0;           // largest half-width of a profile across an edge
  double sample_step_px = 0.5;      // spacing of profiles along a side
  double corner_margin_px = 1.5;    // no profiles closer than this to a corner (plus 5 % of side)
  double min_contrast_dn = 12.0;    // profiles with less dark-light difference are dropped
  double outlier_sigmas = 3.0;      // robust line fit: residual threshold in MAD sigmas
  bool coarse_search = true;        // first round: strongest step within ~1 border cell
  int min_iterations = 3;           // profile -> line -> corner rounds (the coarse one included)
  int max_iterations = 8;
  double convergence_px = 0.002;    // stop when no corner moves more than this
  // Band model (step 2b above): after the integral rounds, each profile (extended inwards to
  // half a cell beyond the border band's inner edge) is fitted to two blurred steps, at the side
  // and at the band's inner edge one cell in, levels and blur free. Bands narrower than
  // model_min_band_px keep the integral method (two steps that close cannot be told apart).
  // More accurate on small and tilted tags, ~3 times slower: off by default.
  bool model_inner_edges = false;
  double model_min_band_px = 2.0;
  int model_rounds = 2;  // band-model rounds after the integral rounds have converged (<= 10)
  int min_points_per_side = 6;      // fewer surviving edge points: refinement fails
  double max_corner_shift_px = 5.0; // a refined corner farther than this from the start fails
  std::string Check() const;        // empty if valid, else what is wrong
};

// An 8-bit grey image (row-major, stride in bytes), OpenCV pixel convention.
struct GrayView {
  int width = 0;
  int height = 0;
  std::size_t stride = 0;
  const unsigned char* data = nullptr;
};

struct QuadRefinement {
  bool ok = false;
  std::string failure;                        // why not, if !ok
  std::array<Eigen::Vector2d, 4> corners_px;  // refined (== the input if !ok), OpenCV convention
  std::array<int, 4> edge_points{};           // inliers per side in the last iteration
  std::array<double, 4> edge_rms_px{};        // RMS line residual per side (pixels)
};

// corners_px: the quad's corners in order around it (either winding), OpenCV convention.
// cells_across: how many border cells span the quad (tag family's width_at_border; 8 for
// tag36h11): the black border band is 1 / cells_across of the side, which bounds the
// profile window. camera: optional, see above.
QuadRefinement RefineQuadEdges(const GrayView& gray, const std::array<Eigen::Vector2d, 4>& corners_px,
                               int cells_across, const EdgeRefineOptions& options,
                               const Camera* camera = nullptr);

}  // namespace meshsteer::detect

#endif  // MESHSTEER_VISION_DETECT_EDGE_REFINE_H_
