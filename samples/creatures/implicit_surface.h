// Smooth implicit bodies: a union of round cones and ellipsoids blended by a smooth minimum.
//
// Value(p) < 0 inside, > 0 outside, 0 on the surface; near the surface it approximates the
// signed distance in metres (it is 1-Lipschitz up to the ellipsoid approximation).
#ifndef MESHSTEER_SAMPLES_CREATURES_IMPLICIT_SURFACE_H_
#define MESHSTEER_SAMPLES_CREATURES_IMPLICIT_SURFACE_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace meshsteer::creatures {

// Interface of anything the surface mesher can polygonise.
class ImplicitSurface {
 public:
  virtual ~ImplicitSurface() = default;
  // Signed value at p (model frame, metres): negative inside.
  virtual double Value(const Eigen::Vector3d& p) const = 0;
  // A box that contains the whole surface (metres).
  virtual Eigen::AlignedBox3d Bounds() const = 0;
};

// One solid of an ImplicitBody.
struct ShapePrimitive {
  enum class Kind { kRoundCone, kEllipsoid };
  Kind kind = Kind::kRoundCone;
  // Round cone: the convex hull of the sphere (a, radius_a) and the sphere (b, radius_b);
  // a capsule when the radii are equal. Requires |radius_a - radius_b| < |b - a|.
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius_a = 0.0;
  double radius_b = 0.0;
  // Ellipsoid: centre `a`, semi-axes `radii` along the columns of `axes` (orthonormal).
  Eigen::Vector3d radii = Eigen::Vector3d::Ones();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  // Skeleton joint whose bone this solid belongs to (used for skinning weights), or -1.
  int joint = -1;

  static ShapePrimitive RoundCone(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  double radius_a, double radius_b, int joint);
  static ShapePrimitive Ellipsoid(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii,
                                  const Eigen::Matrix3d& axes, int joint);
  // Signed distance (exact for round cones, a first-order approximation for ellipsoids).
  double Distance(const Eigen::Vector3d& p) const;
  Eigen::AlignedBox3d Bounds() const;
};

// Smooth union f = -k log(sum_i exp(-d_i / k)) of its primitives, k = blend_radius_m; terms
// with d_i > min_j d_j + 24 k (relative weight < 4e-11) are dropped. The
// blend fills concave corners and inflates overlaps by at most k log(n); gaps narrower than
// about 2 k log 2 between primitives get bridged, so keep separate parts further apart.
class ImplicitBody : public ImplicitSurface {
 public:
  explicit ImplicitBody(double blend_radius_m) : blend_radius_m_(blend_radius_m) {}
  void Add(const ShapePrimitive& primitive);
  const std::vector<ShapePrimitive>& primitives() const { return primitives_; }
  double blend_radius_m() const { return blend_radius_m_; }

  double Value(const Eigen::Vector3d& p) const override;
  Eigen::AlignedBox3d Bounds() const override;

 private:
  double blend_radius_m_;
  std::vector<ShapePrimitive> primitives_;
  // Bounding sphere per primitive (centre, radius) for culling far primitives in Value().
  std::vector<Eigen::Vector4d> spheres_;
};

// Central-difference gradient of f at p (step in metres).
Eigen::Vector3d NumericGradient(const ImplicitSurface& f, const Eigen::Vector3d& p,
                                double step_m = 1e-5);

// Moves p onto the zero set of f by Newton steps along the (forward-difference) gradient;
// returns the new point. If `normal` is given it receives the unit gradient of the last step.
Eigen::Vector3d ProjectToSurface(const ImplicitSurface& f, const Eigen::Vector3d& p,
                                 int iterations = 3, Eigen::Vector3d* normal = nullptr);

}  // namespace meshsteer::creatures

#endif  // MESHSTEER_SAMPLES_CREATURES_IMPLICIT_SURFACE_H_
