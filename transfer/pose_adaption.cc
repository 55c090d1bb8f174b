#include "transfer/pose_adaption.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace meshsteer {

std::string PoseAdaptionOptions::Check() const {
  std::ostringstream why;
  if (!(min_speed > 0) || !(max_speed >= min_speed)) why << "need 0 < min_speed <= max_speed; ";
  return why.str();
}

namespace {

// z-scored columns and their forward differences (last row repeats the previous difference).
void Normalise(const Eigen::MatrixXd& a, Eigen::MatrixXd* z, Eigen::MatrixXd* delta) {
  const int f = static_cast<int>(a.rows());
  const Eigen::RowVectorXd mean = a.colwise().mean();
  Eigen::RowVectorXd sd = ((a.rowwise() - mean).colwise().squaredNorm() / std::max(1, f)).cwiseSqrt();
  for (int c = 0; c < sd.size(); ++c) sd(c) = std::max(sd(c), 1e-12);
  *z = (a.rowwise() - mean).array().rowwise() / sd.array();
  delta->resize(f, a.cols());
  for (int i = 0; i < f; ++i) {
    const int i0 = i + 1 < f ? i : std::max(0, i - 1);
    const int i1 = i + 1 < f ? i + 1 : i;
    delta->row(i) = z->row(i1) - z->row(i0);
  }
}

double PairCost(const Eigen::MatrixXd& zm, const Eigen::MatrixXd& dm, const Eigen::MatrixXd& zv,
                const Eigen::MatrixXd& dv, int j, int i) {
  double c = 0.0;
  for (int l = 0; l < zm.cols(); ++l) {
    c += std::abs(zm(j, l) - zv(i, l));
    const double s = dm(j, l) * dv(i, l);
    c += 0.5 * (1.0 - (s > 0 ? 1.0 : (s < 0 ? -1.0 : 0.0)));
  }
  return c;
}

}  // namespace

FeatureAdaption AdaptPose(const PoseAdaptionOptions& options, const Eigen::MatrixXd& mesh_angles,
                          const Eigen::MatrixXd& mocap_angles,
                          const Eigen::MatrixXd& mesh_features,
                          const Eigen::MatrixXd& mocap_features, bool mesh_cyclic,
                          PoseAdaptionReport* report) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("pose adaption options", "", why);
  if (mesh_angles.cols() != mocap_angles.cols() || mesh_features.cols() != mocap_features.cols())
    ThrowInputError("pose adaption", "", "mesh and marker parameters differ in size");
  const int fn = static_cast<int>(mesh_angles.rows()), fm = static_cast<int>(mocap_angles.rows());
  if (fn < 2 || fm < 2) ThrowInputError("pose adaption", "", "needs at least 2 frames on each side");
  PoseAdaptionReport rep;
  rep.performed = true;
  rep.cyclic = options.cyclic == PoseAdaptionOptions::Cyclic::kYes ||
               (options.cyclic == PoseAdaptionOptions::Cyclic::kAuto && mesh_cyclic);
  Eigen::MatrixXd zm, dm, zv, dv;
  Normalise(mocap_angles, &zm, &dm);
  Normalise(mesh_angles, &zv, &dv);
  rep.mapping.assign(fm, 0);
  if (mesh_angles.cols() > 0) {
    if (rep.cyclic) {
      double best = std::numeric_limits<double>::infinity();
      // Log-spaced speeds about 2 % apart.
      const int speeds = std::max(2, static_cast<int>(std::ceil(std::log(options.max_speed / options.min_speed) / std::log(1.02)))) + 1;
      for (int si = 0; si < speeds; ++si) {
        const double speed = options.min_speed *
            std::pow(options.max_speed / options.min_speed, speeds > 1 ? si / (speeds - 1.0) : 0.0);
        for (double phase = 0; phase < fn; phase += 0.25) {
          double cost = 0.0;
          for (int j = 0; j < fm && cost < best; ++j) {
            int i = static_cast<int>(std::lround(phase + speed * j)) % fn;
            cost += PairCost(zm, dm, zv, dv, j, i);
          }
          if (cost < best) {
            best = cost;
            rep.phase = phase;
            rep.speed = speed;
          }
        }
      }
      for (int j = 0; j < fm; ++j)
        rep.mapping[j] = static_cast<int>(std::lround(rep.phase + rep.speed * j)) % fn;
      rep.mean_cost = best / fm;
    } else {
      // DTW with steps (1,1), (1,2), (2,1): slopes between 1/2 and 2.
      const double inf = std::numeric_limits<double>::infinity();
      Eigen::MatrixXd acc = Eigen::MatrixXd::Constant(fm, fn, inf);
      Eigen::MatrixXi from = Eigen::MatrixXi::Constant(fm, fn, -1);
      for (int i = 0; i < fn; ++i) acc(0, i) = PairCost(zm, dm, zv, dv, 0, i);  // free start
      for (int j = 1; j < fm; ++j)
        for (int i = 0; i < fn; ++i) {
          const double c = PairCost(zm, dm, zv, dv, j, i);
          double b = inf;
          int arg = -1;
          const int cand_j[3] = {j - 1, j - 1, j - 2};
          const int cand_i[3] = {i - 1, i - 2, i - 1};
          for (int s = 0; s < 3; ++s) {
            if (cand_j[s] < 0 || cand_i[s] < 0) continue;
            if (acc(cand_j[s], cand_i[s]) < b) {
              b = acc(cand_j[s], cand_i[s]);
              arg = s;
            }
          }
          if (j == 1 && arg < 0 && i >= 0) {  // allow (1,0) at the very start
            b = acc(0, i);
            arg = 3;
          }
          if (arg >= 0) {
            acc(j, i) = b + c;
            from(j, i) = arg;
          }
        }
      int i = 0;
      acc.row(fm - 1).minCoeff(&i);
      rep.mean_cost = acc(fm - 1, i) / fm;
      int j = fm - 1;
      while (j >= 0) {
        rep.mapping[j] = i;
        const int s = from(j, i);
        if (j == 0 || s < 0) {
          for (int jj = j - 1; jj >= 0; --jj) rep.mapping[jj] = i;
          break;
        }
        if (s == 0) { --j; --i; }
        else if (s == 1) { --j; i -= 2; }
        else if (s == 2) { rep.mapping[j - 1] = i; j -= 2; --i; }
        else { --j; }
        i = std::max(i, 0);
      }
    }
  }
  FeatureAdaption adaption;
  if (options.variance_adaption) {
    const int d = static_cast<int>(mesh_features.cols());
    adaption.scale.resize(d);
    adaption.offset.resize(d);
    const Eigen::VectorXd mu_v = mesh_features.colwise().mean().transpose();
    const Eigen::VectorXd mu_m = mocap_features.colwise().mean().transpose();
    int constant = 0;
    for (int c = 0; c < d; ++c) {
      const double sv = std::sqrt((mesh_features.col(c).array() - mu_v(c)).square().mean());
      const double sm = std::sqrt((mocap_features.col(c).array() - mu_m(c)).square().mean());
      if (!(sm > 1e-9 * (std::abs(mu_m(c)) + 1e-9))) {
        ++constant;
        adaption.scale(c) = 0.0;  // constant on the marker side: no information, use the mesh mean
      } else {
        adaption.scale(c) = sv / sm;
      }
      adaption.offset(c) = mu_v(c) - adaption.scale(c) * mu_m(c);
    }
    if (constant == d)
      ThrowInputError("markers", "", "the training markers are constant in time: no pose "
                                     "parameter changes, nothing to adapt to");
  }
  if (report) *report = rep;
  return adaption;
}

}  // namespace meshsteer
