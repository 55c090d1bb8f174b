#include "samples/creatures/implicit_surface.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace meshsteer::creatures {
namespace {

double Sign(double x) { return x < 0.0 ? -1.0 : (x > 0.0 ? 1.0 : 0.0); }

// Exact signed distance to a round cone (Inigo Quilez, "distance functions").
double RoundConeDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                         const Eigen::Vector3d& b, double r1, double r2) {
  const Eigen::Vector3d ba = b - a;
  const double l2 = ba.squaredNorm();
  const double rr = r1 - r2;
  const double a2 = l2 - rr * rr;
  const double il2 = 1.0 / l2;
  const Eigen::Vector3d pa = p - a;
  const double y = pa.dot(ba);
  const double z = y - l2;
  const double x2 = (pa * l2 - ba * y).squaredNorm();
  const double y2 = y * y * l2;
  const double z2 = z * z * l2;
  const double k = Sign(rr) * rr * rr * x2;
  if (Sign(z) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - r2;
  if (Sign(y) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - r1;
  return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - r1;
}

}  // namespace

ShapePrimitive ShapePrimitive::RoundCone(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                         double radius_a, double radius_b, int joint) {
  MESHSTEER_CHECK(radius_a > 0.0 && radius_b > 0.0);
  MESHSTEER_CHECK(std::abs(radius_a - radius_b) < (b - a).norm())
      << "round cone radii " << radius_a << ", " << radius_b << " too different for length "
      << (b - a).norm();
  ShapePrimitive s;
  s.kind = Kind::kRoundCone;
  s.a = a;
  s.b = b;
  s.radius_a = radius_a;
  s.radius_b = radius_b;
  s.joint = joint;
  return s;
}

ShapePrimitive ShapePrimitive::Ellipsoid(const Eigen::Vector3d& centre,
                                         const Eigen::Vector3d& radii,
                                         const Eigen::Matrix3d& axes, int joint) {
  MESHSTEER_CHECK(radii.minCoeff() > 0.0);
  ShapePrimitive s;
  s.kind = Kind::kEllipsoid;
  s.a = centre;
  s.b = centre;
  s.radii = radii;
  s.axes = axes;
  s.joint = joint;
  return s;
}

double ShapePrimitive::Distance(const Eigen::Vector3d& p) const {
  if (kind == Kind::kRoundCone) return RoundConeDistance(p, a, b, radius_a, radius_b);
  // Ellipsoid: d ~ k0 (k0 - 1) / k1 with k0 = |q / r|, k1 = |q / r^2| (Quilez).
  const Eigen::Vector3d q = axes.transpose() * (p - a);
  const double k0 = q.cwiseQuotient(radii).norm();
  const double k1 = q.cwiseQuotient(radii.cwiseProduct(radii)).norm();
  if (k1 < 1e-12) return -radii.minCoeff();
  return k0 * (k0 - 1.0) / k1;
}

Eigen::AlignedBox3d ShapePrimitive::Bounds() const {
  Eigen::AlignedBox3d box;
  if (kind == Kind::kRoundCone) {
    box.extend(a - Eigen::Vector3d::Constant(radius_a));
    box.extend(a + Eigen::Vector3d::Constant(radius_a));
    box.extend(b - Eigen::Vector3d::Constant(radius_b));
    box.extend(b + Eigen::Vector3d::Constant(radius_b));
  } else {
    const double r = radii.maxCoeff();
    box.extend(a - Eigen::Vector3d::Constant(r));
    box.extend(a + Eigen::Vector3d::Constant(r));
  }
  return box;
}

void ImplicitBody::Add(const ShapePrimitive& primitive) {
  primitives_.push_back(primitive);
  const Eigen::AlignedBox3d box = primitive.Bounds();
  Eigen::Vector4d sphere;
  sphere.head<3>() = box.center();
  sphere[3] = 0.5 * box.diagonal().norm();
  spheres_.push_back(sphere);
}

double ImplicitBody::Value(const Eigen::Vector3d& p) const {
  MESHSTEER_CHECK(!primitives_.empty());
  const size_t n = primitives_.size();
  const double k = blend_radius_m_;
  const double cutoff = 24.0 * k;
  // Lower bounds from the bounding spheres; the primitive with the smallest bound first.
  double lb_stack[64];
  std::vector<double> lb_heap;
  double* lb = lb_stack;
  if (n > 64) {
    lb_heap.resize(n);
    lb = lb_heap.data();
  }
  size_t first = 0;
  for (size_t i = 0; i < n; ++i) {
    lb[i] = (p - spheres_[i].head<3>()).norm() - spheres_[i][3];
    if (lb[i] < lb[first]) first = i;
  }
  double d_stack[64];
  std::vector<double> d_heap;
  double* dist = d_stack;
  if (n > 64) {
    d_heap.resize(n);
    dist = d_heap.data();
  }
  // Any exact distance bounds the minimum from above; primitives whose lower bound exceeds
  // it by the cutoff cannot contribute.
  const double d_first = primitives_[first].Distance(p);
  double d_min = d_first;
  for (size_t i = 0; i < n; ++i) {
    if (i == first) {
      dist[i] = d_first;
    } else if (lb[i] > d_first + cutoff) {
      dist[i] = std::numeric_limits<double>::infinity();
    } else {
      dist[i] = primitives_[i].Distance(p);
      d_min = std::min(d_min, dist[i]);
    }
  }
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double e = dist[i] - d_min;
    if (e < cutoff) sum += std::exp(-e / k);
  }
  return d_min - k * std::log(sum);
}

Eigen::AlignedBox3d ImplicitBody::Bounds() const {
  Eigen::AlignedBox3d box;
  for (const ShapePrimitive& s : primitives_) box.extend(s.Bounds());
  // The blend can only grow the union by k log(n).
  const double grow = blend_radius_m_ * std::log(std::max<size_t>(2, primitives_.size()));
  box.min() -= Eigen::Vector3d::Constant(grow);
  box.max() += Eigen::Vector3d::Constant(grow);
  return box;
}

Eigen::Vector3d NumericGradient(const ImplicitSurface& f, const Eigen::Vector3d& p,
                                double step_m) {
  Eigen::Vector3d g;
  for (int c = 0; c < 3; ++c) {
    Eigen::Vector3d lo = p, hi = p;
    lo[c] -= step_m;
    hi[c] += step_m;
    g[c] = (f.Value(hi) - f.Value(lo)) / (2.0 * step_m);
  }
  return g;
}

Eigen::Vector3d ProjectToSurface(const ImplicitSurface& f, const Eigen::Vector3d& p,
                                 int iterations, Eigen::Vector3d* normal) {
  const double step = 1e-6;
  Eigen::Vector3d x = p;
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (int it = 0; it < std::max(1, iterations); ++it) {
    const double v = f.Value(x);
    for (int c = 0; c < 3; ++c) {
      Eigen::Vector3d xs = x;
      xs[c] += step;
      g[c] = (f.Value(xs) - v) / step;
    }
    const double g2 = g.squaredNorm();
    if (g2 < 1e-12) break;
    if (iterations > 0) x -= (v / g2) * g;
    if (std::abs(v) < 1e-10) break;
  }
  if (normal) {
    const double n = g.norm();
    *normal = n > 1e-12 ? Eigen::Vector3d(g / n) : Eigen::Vector3d::Zero();
  }
  return x;
}

}  // namespace meshsteer::creatures
