#include "transfer/shape_model.h"

#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "core/error.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {

std::string ShapeModelOptions::Check() const {
  std::ostringstream why;
  if (max_modes < 0) why << "max_modes must be >= 0; ";
  if (!(variance_fraction > 0 && variance_fraction <= 1)) why << "variance_fraction must be in (0, 1]; ";
  if (procrustes_iterations < 0) why << "procrustes_iterations must be >= 0; ";
  return why.str();
}

Eigen::Matrix3Xd PartShapeModel::Shape(const Eigen::VectorXd& c) const {
  Eigen::VectorXd x = mean;
  if (c.size() > 0) x.noalias() += modes * c;
  return Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, num_vertices());
}

namespace {

Rigid3 Fit(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target) {
  RigidFitAccumulator acc;
  for (int i = 0; i < source.cols(); ++i) acc.Add(source.col(i), target.col(i));
  return acc.Solve();
}

}  // namespace

std::vector<PartShapeModel> BuildShapeModels(const ShapeModelOptions& options,
                                             const Eigen::Matrix3Xd& rest,
                                             const std::vector<Eigen::Matrix3Xd>& frames,
                                             const std::vector<std::vector<int>>& parts,
                                             std::vector<PartTrainingFit>* fits) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("shape model options", "", why);
  const int f_count = static_cast<int>(frames.size());
  if (f_count < 1) ThrowInputError("mesh sequence", "", "no frames");
  std::vector<PartShapeModel> models(parts.size());
  if (fits) fits->assign(parts.size(), PartTrainingFit());
  for (size_t p = 0; p < parts.size(); ++p) {
    const auto& verts = parts[p];
    const int n = static_cast<int>(verts.size());
    const std::string where = "part " + std::to_string(p + 1);
    if (n < 3) ThrowInputError("segmentation", where, "degenerate part: fewer than 3 vertices");
    Eigen::Matrix3Xd rest_part(3, n);
    for (int i = 0; i < n; ++i) rest_part.col(i) = rest.col(verts[i]);
    const Eigen::Vector3d origin = rest_part.rowwise().mean();
    rest_part.colwise() -= origin;
    {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(rest_part * rest_part.transpose());
      const double l1 = es.eigenvalues()(1), l2 = es.eigenvalues()(2);
      if (!(l2 > 0) || l1 < 1e-10 * l2)
        ThrowInputError("segmentation", where,
                        "degenerate part: its " + std::to_string(n) + " vertices are collinear");
    }
    std::vector<Eigen::Matrix3Xd> part_frames(f_count, Eigen::Matrix3Xd(3, n));
    for (int f = 0; f < f_count; ++f)
      for (int i = 0; i < n; ++i) part_frames[f].col(i) = frames[f].col(verts[i]);
    // Generalised Procrustes: align to the current template (rest first, then the mean).
    Eigen::Matrix3Xd tmpl = rest_part;
    std::vector<Rigid3> poses(f_count);
    Eigen::Matrix3Xd mean(3, n);
    for (int it = 0; it <= options.procrustes_iterations; ++it) {
      mean.setZero();
      for (int f = 0; f < f_count; ++f) {
        poses[f] = Fit(tmpl, part_frames[f]);  // frame_from_template
        const Eigen::Matrix3d rt = poses[f].rotation.conjugate().toRotationMatrix();
        mean += rt * (part_frames[f].colwise() - poses[f].translation);
      }
      mean /= f_count;
      // Re-centre and keep the orientation of the previous template (so the part-local frame
      // stays the rest frame up to the small Procrustes drift).
      const Eigen::Vector3d c = mean.rowwise().mean();
      mean.colwise() -= c;
      const Rigid3 tmpl_from_mean = Fit(mean, tmpl);
      tmpl = tmpl_from_mean.rotation.toRotationMatrix() * mean;  // centred like mean
    }
    mean = tmpl;
    // Final poses and aligned samples.
    Eigen::MatrixXd samples(3 * n, f_count);
    for (int f = 0; f < f_count; ++f) {
      poses[f] = Fit(mean, part_frames[f]);
      const Eigen::Matrix3d rt = poses[f].rotation.conjugate().toRotationMatrix();
      Eigen::Matrix3Xd aligned = rt * (part_frames[f].colwise() - poses[f].translation);
      samples.col(f) = Eigen::Map<const Eigen::VectorXd>(aligned.data(), 3 * n) -
                       Eigen::Map<const Eigen::VectorXd>(mean.data(), 3 * n);
    }
    // PCA in the F x F Gram form; eigenvalues of the scatter / (F - 1).
    PartShapeModel& model = models[p];
    model.vertices = verts;
    model.mean = Eigen::Map<const Eigen::VectorXd>(mean.data(), 3 * n);
    model.rest_origin = origin;
    const Eigen::MatrixXd centred = samples.colwise() - samples.rowwise().mean();
    // samples are already deviations from the Procrustes mean; the PCA mean is that mean plus
    // the average deviation (zero up to alignment drift): fold it into the mean.
    model.mean += samples.rowwise().mean();
    // PCA by a thin SVD of the centred samples (3n x F): orthonormal modes to machine precision.
    Eigen::BDCSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinU);
    const Eigen::VectorXd sv = svd.singularValues();
    const Eigen::VectorXd ev = sv.array().square();
    const double total = ev.sum();
    int k = 0;
    double kept = 0.0;
    // Relative to the part's own extent too, so a rigid part keeps no noise modes.
    const double floor = std::max(1e-12 * total, 1e-20 * mean.squaredNorm());
    while (k < options.max_modes && k < ev.size() && ev(k) > floor &&
           (total <= 0 || kept / total < options.variance_fraction)) {
      kept += ev(k);
      ++k;
    }
    model.explained = total > 0 ? kept / total : 1.0;
    model.modes = svd.matrixU().leftCols(k);
    model.variances = ev.head(k) / std::max(1, f_count - 1);
    if (fits) {
      PartTrainingFit& fit = (*fits)[p];
      fit.world_from_part = poses;
      for (int f = 0; f < f_count; ++f) {
        const Eigen::VectorXd dev = samples.col(f) - samples.rowwise().mean();
        fit.coefficients.push_back(model.modes.transpose() * dev);
      }
    }
  }
  return models;
}

}  // namespace meshsteer
