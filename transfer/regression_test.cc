#include "transfer/regression.h"

#include <random>

#include <Eigen/Cholesky>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

TEST(RegressionTest, RecoversALinearMapWithTinyLambda) {
  std::mt19937 rng(testing::TestSeed());
  std::normal_distribution<double> n(0.0, 1.0);
  const int f = 40, d = 5, o = 3;
  Eigen::MatrixXd x(f, d), a(d, o);
  for (int i = 0; i < x.size(); ++i) x.data()[i] = n(rng) * (1 + i % 3);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = n(rng);
  const Eigen::MatrixXd y = (x * a).rowwise() + Eigen::RowVector3d(1, 2, 3);
  RidgeRegression r;
  r.Fit({}, x, y);
  for (int i = 0; i < 5; ++i) {
    const Eigen::VectorXd p = r.Predict(x.row(i).transpose());
    EXPECT_LT((p - y.row(i).transpose()).norm(), 1e-3);
  }
  EXPECT_LT(r.group_loo_rms()[0], 1e-3);
}

TEST(RegressionTest, ZeroNoiseCovarianceGivesThePlainFit) {
  std::mt19937 rng(testing::TestSeed() + 7);
  std::normal_distribution<double> n(0.0, 1.0);
  const int f = 15, d = 9;
  Eigen::MatrixXd x(f, d), y(f, 2);
  for (int i = 0; i < x.size(); ++i) x.data()[i] = n(rng);
  for (int i = 0; i < f; ++i) y.row(i) << x.row(i).head(4).sum() + 0.1 * n(rng), n(rng);
  RidgeRegression plain, zero;
  plain.Fit({}, x, y, {{0, 1}, {1, 1}});
  zero.Fit({}, x, y, {{0, 1}, {1, 1}}, Eigen::MatrixXd::Zero(d, d));
  EXPECT_EQ(plain.group_relative_lambdas(), zero.group_relative_lambdas());
  EXPECT_LT((plain.weights_ - zero.weights_).cwiseAbs().maxCoeff(), 1e-9);
}

// Errors in variables: the target depends on two features, one of which the inputs at
// prediction time carry heavy noise on. Told the noise covariance, the fit leans on the clean
// feature (and the noisy one's clean copy), and predicts noisy inputs better than the plain fit.
TEST(RegressionTest, NoiseCovarianceMakesPredictionsRobustToNoisyInputs) {
  std::mt19937 rng(testing::TestSeed() + 8);
  std::normal_distribution<double> n(0.0, 1.0);
  const int f = 30, d = 3;
  auto sample = [&](int count, double noise, Eigen::MatrixXd* x, Eigen::VectorXd* y) {
    x->resize(count, d);
    y->resize(count);
    for (int i = 0; i < count; ++i) {
      const double a = n(rng), b = n(rng);
      // Feature 0 = a (noisy at test time), 1 = a + 0.3 b (clean), 2 = b (clean).
      (*x)(i, 0) = a + noise * n(rng);
      (*x)(i, 1) = a + 0.3 * b;
      (*x)(i, 2) = b;
      (*y)(i) = a;
    }
  };
  Eigen::MatrixXd x, xt;
  Eigen::VectorXd y, yt;
  sample(f, 0.0, &x, &y);
  const double sigma = 1.0;
  sample(400, sigma, &xt, &yt);
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(d, d);
  cov(0, 0) = sigma * sigma;
  RidgeRegression plain, aware;
  plain.Fit({}, x, y);
  aware.Fit({}, x, y, {}, cov);
  double sse_plain = 0.0, sse_aware = 0.0;
  for (int i = 0; i < xt.rows(); ++i) {
    sse_plain += std::pow(plain.Predict(xt.row(i).transpose())(0) - yt(i), 2);
    sse_aware += std::pow(aware.Predict(xt.row(i).transpose())(0) - yt(i), 2);
  }
  const double rms_plain = std::sqrt(sse_plain / xt.rows());
  const double rms_aware = std::sqrt(sse_aware / xt.rows());
  // The exact relation y = x1 - 0.3 x2 has no noise: the aware fit finds it.
  EXPECT_LT(rms_aware, 0.05);
  EXPECT_GT(rms_plain, 0.3);
}

TEST(RegressionTest, BadNoiseCovarianceIsAnInputError) {
  Eigen::MatrixXd x(4, 2), y(4, 1);
  x << 1, 2, 3, 4, 5, 7, 2, 1;
  y << 1, 2, 3, 4;
  RidgeRegression r;
  EXPECT_THROW(r.Fit({}, x, y, {}, Eigen::MatrixXd::Zero(3, 3)), InputError);
  Eigen::MatrixXd asym = Eigen::MatrixXd::Zero(2, 2);
  asym(0, 1) = 1.0;
  EXPECT_THROW(r.Fit({}, x, y, {}, asym), InputError);
  Eigen::MatrixXd nan = Eigen::MatrixXd::Zero(2, 2);
  nan(1, 1) = NAN;
  EXPECT_THROW(r.Fit({}, x, y, {}, nan), InputError);
  RidgeOptions bad;
  bad.noise_penalty_scale = -1.0;
  EXPECT_FALSE(bad.Check().empty());
}

TEST(RegressionTest, ClosedFormLeaveOneOutMatchesBruteForce) {
  std::mt19937 rng(testing::TestSeed() + 1);
  std::normal_distribution<double> n(0.0, 1.0);
  const int f = 12, d = 20;  // more features than samples
  Eigen::MatrixXd x(f, d), y(f, 2);
  for (int i = 0; i < x.size(); ++i) x.data()[i] = n(rng);
  for (int i = 0; i < f; ++i) y.row(i) << x.row(i).head(3).sum() + 0.1 * n(rng), n(rng);
  // Inputs with unit column scale already, so the z-scoring of each fold changes nothing...
  // except it does (each fold has its own scale); use the full-data scale by pre-scaling and
  // compare with an explicit ridge solve per fold at the same absolute lambda.
  RidgeOptions options;
  options.fixed_relative_lambda = 0.3;
  RidgeRegression full;
  full.Fit(options, x, y, {{0, 1}, {1, 1}});
  const Eigen::RowVectorXd mean = x.colwise().mean();
  Eigen::MatrixXd xs = x.rowwise() - mean;
  for (int j = 0; j < d; ++j) xs.col(j) /= full.x_scale_(j);
  const double lambda = 0.3 * (xs * xs.transpose()).trace() / f;
  double sse = 0.0;
  for (int i = 0; i < f; ++i) {
    Eigen::MatrixXd xt(f - 1, d);
    Eigen::VectorXd yt(f - 1);
    for (int r = 0, c = 0; r < f; ++r) {
      if (r == i) continue;
      xt.row(c) = xs.row(r);
      yt(c++) = y(r, 0);
    }
    const Eigen::RowVectorXd xm = xt.colwise().mean();
    const double ym = yt.mean();
    const Eigen::MatrixXd xc = xt.rowwise() - xm;
    const Eigen::VectorXd w = (xc.transpose() * xc + lambda * Eigen::MatrixXd::Identity(d, d))
                                  .ldlt().solve(xc.transpose() * (yt.array() - ym).matrix());
    const double pred = ym + (xs.row(i) - xm).dot(w);
    sse += (pred - y(i, 0)) * (pred - y(i, 0));
  }
  EXPECT_NEAR(full.group_loo_rms()[0], std::sqrt(sse / f), 1e-9);
}

TEST(RegressionTest, ConstantFeaturesAreIgnoredAndBadInputThrows) {
  Eigen::MatrixXd x(4, 2), y(4, 1);
  x << 1, 5, 2, 5, 3, 5, 4, 5;
  y << 2, 4, 6, 8;
  RidgeRegression r;
  r.Fit({}, x, y);
  EXPECT_NEAR(r.Predict(Eigen::Vector2d(2.5, 5))(0), 5.0, 1e-3);
  EXPECT_TRUE(r.Predict(Eigen::Vector2d(2.5, 7)).allFinite());
  EXPECT_THROW(r.Fit({}, x.topRows(1), y.topRows(1)), InputError);
  x(0, 0) = NAN;
  EXPECT_THROW(r.Fit({}, x, y), InputError);
}

}  // namespace
}  // namespace meshsteer
