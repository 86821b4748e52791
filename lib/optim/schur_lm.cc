#include "lib/optim/schur_lm.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include "lib/geometry/rotation.h"
#include "lib/optim/cost_functions.h"
#include "lib/util/thread_pool.h"

namespace mvg {
namespace {

// Ceres 2.1's defaults for the trust-region minimizer and LM strategy.
constexpr double kMinDiagonal = 1e-6;
constexpr double kMaxDiagonal = 1e32;
constexpr double kMinRelativeDecrease = 1e-3;
constexpr double kMaxTrustRegionRadius = 1e16;
constexpr double kMinTrustRegionRadius = 1e-32;
constexpr int kMaxConsecutiveInvalidSteps = 5;
// The points' chunks: fixed, so the sums do not depend on the thread count.
constexpr int kNumChunks = 8;
// Camera-side columns of one observation: its pose (6) and its camera's
// free parameters (FULL_OPENCV: 12).
constexpr int kMaxColumns = 18;

using Clock = std::chrono::steady_clock;
using RowVector3 = Eigen::Matrix<double, 1, 3>;
using Matrix2C = Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::ColMajor, 2, kMaxColumns>;
using MatrixC3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::ColMajor, kMaxColumns, 3>;
using MatrixCC = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxColumns, kMaxColumns>;
using VectorC = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxColumns, 1>;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Where an observation's camera-side columns sit in the reduced system: a
// segment for its pose and one for its camera, either absent (-1).
struct Columns {
  int pose = -1;    // First of 6 columns.
  int camera = -1;  // First of num_camera columns.
  int num_camera = 0;
  int size() const { return (pose >= 0 ? 6 : 0) + (camera >= 0 ? num_camera : 0); }
};

// The linearization of one observation: corrected residual, its Jacobian
// with respect to the camera-side columns (2 x Columns::size()) and to the
// point (2 x 3), at the current iterate.
struct Linearized {
  Eigen::Vector2d residual;
  Eigen::Matrix<double, 2, 3> point;
  Matrix2C columns;
};

// 1/2 rho(s), s = |r|^2 (s / 2 without a loss): an observation's cost.
double HalfLoss(const ceres::LossFunction* loss, double sq_norm) {
  if (loss == nullptr) return sq_norm / 2;
  double rho[3];
  loss->Evaluate(sq_norm, rho);
  return rho[0] / 2;
}

// Ceres's Corrector (ceres/internal/corrector.cc): the residual and
// Jacobian rescaled so that the Gauss-Newton model of 1/2 rho(|r|^2)
// matches its first two derivatives.
struct LossCorrection {
  double sqrt_rho1 = 1;
  double residual_scaling = 1;
  double alpha_sq_norm = 0;

  LossCorrection(const ceres::LossFunction* loss, double sq_norm, double* cost) {
    if (loss == nullptr) {
      *cost = sq_norm / 2;
      return;
    }
    double rho[3];
    loss->Evaluate(sq_norm, rho);
    *cost = rho[0] / 2;
    sqrt_rho1 = std::sqrt(rho[1]);
    residual_scaling = sqrt_rho1;
    if (sq_norm == 0 || rho[2] <= 0) return;
    const double alpha = 1 - std::sqrt(1 + 2 * sq_norm * rho[2] / rho[1]);
    residual_scaling = sqrt_rho1 / (1 - alpha);
    alpha_sq_norm = alpha / sq_norm;
  }

  // J <- sqrt(rho') (I - alpha r r^T / |r|^2) J, r the uncorrected residual.
  template <typename Matrix>
  void CorrectJacobian(const Eigen::Vector2d& residual, Matrix* jacobian) const {
    if (alpha_sq_norm == 0) {
      *jacobian *= sqrt_rho1;
      return;
    }
    const Eigen::Matrix2d projection = Eigen::Matrix2d::Identity() - alpha_sq_norm * residual * residual.transpose();
    *jacobian = sqrt_rho1 * (projection * *jacobian);
  }
};

// Adds M (rows and columns in the order of `rows` and `cols`) into the
// reduced matrix, segment by segment.
template <typename Matrix>
void Scatter(const Columns& rows, const Columns& cols, const Matrix& M, double sign, Eigen::MatrixXd* S) {
  const int row_segments[2][3] = {{rows.pose, 0, rows.pose >= 0 ? 6 : 0},
                                  {rows.camera, rows.pose >= 0 ? 6 : 0, rows.camera >= 0 ? rows.num_camera : 0}};
  const int col_segments[2][3] = {{cols.pose, 0, cols.pose >= 0 ? 6 : 0},
                                  {cols.camera, cols.pose >= 0 ? 6 : 0, cols.camera >= 0 ? cols.num_camera : 0}};
  for (const auto& r : row_segments) {
    if (r[2] == 0) continue;
    for (const auto& c : col_segments) {
      if (c[2] == 0) continue;
      S->block(r[0], c[0], r[2], c[2]).noalias() += sign * M.block(r[1], c[1], r[2], c[2]);
    }
  }
}

// The camera-side entries of a reduced-system vector for one observation.
VectorC Gather(const Columns& columns, const Eigen::VectorXd& v) {
  VectorC out(columns.size());
  int k = 0;
  if (columns.pose >= 0) {
    out.segment<6>(0) = v.segment<6>(columns.pose);
    k = 6;
  }
  if (columns.camera >= 0) out.segment(k, columns.num_camera) = v.segment(columns.camera, columns.num_camera);
  return out;
}

void ScatterVector(const Columns& columns, const VectorC& values, Eigen::VectorXd* v) {
  int k = 0;
  if (columns.pose >= 0) {
    v->segment<6>(columns.pose) += values.segment<6>(0);
    k = 6;
  }
  if (columns.camera >= 0) v->segment(columns.camera, columns.num_camera) += values.segment(k, columns.num_camera);
}

class SchurLmSolver {
 public:
  SchurLmSolver(const SchurLmOptions& options, SchurLmProblem* problem) : options_(options), problem_(*problem) {
    Layout();
  }

  void Solve(ceres::Solver::Summary* summary);

 private:
  void Layout();
  // The observations' residuals (and with `linearize` their corrected
  // Jacobians, the points' normal blocks and the gradient) at the values in
  // the buffer; false where a residual cannot be evaluated.
  bool Evaluate(bool linearize, double* cost);
  // The LM step at `radius` into step_c_ and step_p_; false when the
  // damped system is not positive definite.
  bool ComputeStep(double radius, double* model_cost_change);
  // Writes x + step into the buffer (saving x) and returns |step| in the
  // values' space.
  double ApplyStep();
  void RestoreSaved();
  double StateNorm() const;
  // visit(values, n) for every free block's values: poses, cameras, points.
  template <typename Visit>
  void ForEachFreeBlock(Visit&& visit) const;
  double GradientMaxNorm() const;
  int NumThreads() const { return options_.num_threads; }

  const SchurLmOptions& options_;
  SchurLmProblem& problem_;

  int num_columns_ = 0;                     // Of the reduced system.
  std::vector<int> pose_column_;            // -1 for a constant pose.
  std::vector<int> camera_column_;          // -1 for a constant camera.
  std::vector<int> camera_num_params_;
  std::vector<size_t> point_begin_;         // Observations of point j: [point_begin_[j], point_begin_[j + 1]).
  std::vector<size_t> chunk_begin_;         // Points of chunk c: [chunk_begin_[c], chunk_begin_[c + 1]).
  std::vector<Columns> columns_;            // Per observation.

  // The linearization at the current iterate.
  std::vector<Linearized> linearized_;
  std::vector<Eigen::Matrix3d> point_normal_;   // J_p^T J_p per point.
  std::vector<Eigen::Vector3d> point_gradient_;
  Eigen::VectorXd camera_gradient_;
  Eigen::VectorXd camera_column_norms_;         // diag(J_c^T J_c).
  struct PoseResidualLinearization {
    double residual = 0;
    Eigen::Matrix<double, 1, 6> jacobian;
  };
  std::vector<PoseResidualLinearization> pose_residuals_;
  // Jacobi scaling from the first linearization (Ceres's jacobi_scaling).
  Eigen::VectorXd camera_scale_;
  std::vector<Eigen::Vector3d> point_scale_;

  // Per chunk partial sums.
  std::vector<Eigen::MatrixXd> chunk_matrix_;
  std::vector<Eigen::VectorXd> chunk_vector_;
  std::vector<Eigen::VectorXd> chunk_norms_;
  std::vector<double> chunk_scalar_;
  std::vector<char> chunk_ok_;

  // The step.
  std::vector<Eigen::Matrix3d> point_inverse_;  // (V_j + D_j)^-1.
  Eigen::VectorXd step_c_;
  std::vector<Eigen::Vector3d> step_p_;
  std::vector<double> saved_;
};

void SchurLmSolver::Layout() {
  const SchurLmProblem& p = problem_;
  pose_column_.assign(p.poses.size(), -1);
  for (size_t i = 0; i < p.poses.size(); ++i) {
    if (!p.pose_constant[i]) {
      pose_column_[i] = num_columns_;
      num_columns_ += 6;
    }
  }
  camera_column_.assign(p.cameras.size(), -1);
  camera_num_params_.assign(p.cameras.size(), 0);
  for (size_t i = 0; i < p.cameras.size(); ++i) {
    VisitCameraModel(p.camera_models[i], [&](auto model) { camera_num_params_[i] = decltype(model)::kNumParams; });
    const std::vector<int>& free = p.camera_tangents[i].free;
    if (!free.empty()) {
      if (static_cast<int>(free.size()) > kMaxColumns - 6) {
        throw std::logic_error("SolveSchurLm: a camera with more than 12 free parameters");
      }
      camera_column_[i] = num_columns_;
      num_columns_ += static_cast<int>(free.size());
    }
  }
  columns_.resize(p.observations.size());
  point_begin_.assign(p.points.size() + 1, 0);
  for (size_t k = 0; k < p.observations.size(); ++k) {
    const SchurLmObservation& o = p.observations[k];
    if (k > 0 && o.point < p.observations[k - 1].point) {
      throw std::logic_error("SolveSchurLm: observations not grouped by point");
    }
    ++point_begin_[o.point + 1];
    Columns& c = columns_[k];
    c.pose = pose_column_[o.pose];
    c.camera = camera_column_[o.camera];
    c.num_camera = static_cast<int>(p.camera_tangents[o.camera].free.size());
  }
  for (size_t j = 0; j < p.points.size(); ++j) point_begin_[j + 1] += point_begin_[j];
  // Chunks of about equal observation counts.
  chunk_begin_.assign(1, 0);
  const size_t total = p.observations.size();
  for (int c = 1; c < kNumChunks; ++c) {
    size_t j = chunk_begin_.back();
    while (j < p.points.size() && point_begin_[j] < total * c / kNumChunks) ++j;
    chunk_begin_.push_back(j);
  }
  chunk_begin_.push_back(p.points.size());

  linearized_.resize(p.observations.size());
  point_normal_.resize(p.points.size());
  point_gradient_.resize(p.points.size());
  point_inverse_.resize(p.points.size());
  step_p_.assign(p.points.size(), Eigen::Vector3d::Zero());
  step_c_.setZero(num_columns_);
  chunk_matrix_.assign(kNumChunks, Eigen::MatrixXd());
  chunk_vector_.assign(kNumChunks, Eigen::VectorXd());
  chunk_norms_.assign(kNumChunks, Eigen::VectorXd());
  chunk_scalar_.assign(kNumChunks, 0.0);
  chunk_ok_.assign(kNumChunks, 1);
  pose_residuals_.resize(p.pose_residuals.size());
  for (const SchurLmPoseResidual& residual : p.pose_residuals) {
    if (pose_column_[residual.pose] < 0) throw std::logic_error("SolveSchurLm: a pose residual on a constant pose");
  }
}

bool SchurLmSolver::Evaluate(bool linearize, double* cost) {
  const SchurLmProblem& p = problem_;
  ParallelFor(kNumChunks, NumThreads(), [&](size_t c) {
    double chunk_cost = 0;
    bool ok = true;
    Eigen::VectorXd& gradient = chunk_vector_[c];
    Eigen::VectorXd& norms = chunk_norms_[c];  // diag(J_c^T J_c).
    if (linearize) {
      gradient.setZero(num_columns_);
      norms.setZero(num_columns_);
    }
    for (size_t j = chunk_begin_[c]; j < chunk_begin_[c + 1] && ok; ++j) {
      const double* xyz = p.points[j];
      const bool point_free = !p.point_constant[j];
      if (linearize) {
        point_normal_[j].setZero();
        point_gradient_[j].setZero();
      }
      for (size_t k = point_begin_[j]; k < point_begin_[j + 1]; ++k) {
        const SchurLmObservation& o = p.observations[k];
        const double* pose = p.poses[o.pose];
        const double* params = p.cameras[o.camera];
        Eigen::Vector2d r;
        if (!linearize) {
          VisitCameraModel(p.camera_models[o.camera], [&](auto model) {
            ok = BundleReprojectionWithJacobians<decltype(model)>(o.xy, pose, pose + 4, xyz, params, r.data(),
                                                                  nullptr, nullptr, nullptr, nullptr);
          });
          if (!ok) break;
          if (o.weight != 1) r *= o.weight;
          chunk_cost += HalfLoss(p.loss, r.squaredNorm());
          continue;
        }
        const Columns& columns = columns_[k];
        Linearized& lin = linearized_[k];
        Eigen::Matrix<double, 2, 3, Eigen::RowMajor> dt, dX;
        double dc[2 * (kMaxColumns - 6)];
        VisitCameraModel(p.camera_models[o.camera], [&](auto model) {
          ok = BundleReprojectionWithJacobians<decltype(model)>(o.xy, pose, pose + 4, xyz, params, r.data(),
                                                                nullptr, dt.data(), dX.data(), dc);
        });
        if (!ok) break;
        // The rotation's tangent (Ceres's EigenQuaternionManifold:
        // q <- [sin|d| d / |d|, cos|d|] q, a rotation by 2 d): dp/dd = -2 [R X]x,
        // and dr/dp = dt (the mirror's sign included).
        lin.columns.resize(2, columns.size());
        int col = 0;
        if (columns.pose >= 0) {
          const Eigen::Vector3d rotated =
              Eigen::Map<const Eigen::Quaterniond>(pose) * Eigen::Map<const Eigen::Vector3d>(xyz);
          lin.columns.leftCols<3>() = -2 * dt * CrossMatrix(rotated);
          lin.columns.middleCols<3>(3) = dt;
          col = 6;
        }
        if (columns.camera >= 0) {
          const int num_params = camera_num_params_[o.camera];
          const CameraTangent& tangent = p.camera_tangents[o.camera];
          const int fx_col = col;
          for (int f : tangent.free) {
            lin.columns(0, col) = dc[f];
            lin.columns(1, col) = dc[num_params + f];
            ++col;
          }
          // A tied fy moves by fy_per_fx times fx's step (CameraParamsManifold).
          if (tangent.fy_per_fx != 0) {
            lin.columns(0, fx_col) += tangent.fy_per_fx * dc[1];
            lin.columns(1, fx_col) += tangent.fy_per_fx * dc[num_params + 1];
          }
        }
        lin.point = dX;
        if (o.weight != 1) {
          r *= o.weight;
          lin.columns *= o.weight;
          lin.point *= o.weight;
        }
        double term = 0;
        const LossCorrection correction(p.loss, r.squaredNorm(), &term);
        chunk_cost += term;
        correction.CorrectJacobian(r, &lin.columns);
        correction.CorrectJacobian(r, &lin.point);
        lin.residual = correction.residual_scaling * r;
        if (point_free) {
          point_normal_[j].noalias() += lin.point.transpose() * lin.point;
          point_gradient_[j].noalias() += lin.point.transpose() * lin.residual;
        }
        ScatterVector(columns, lin.columns.transpose() * lin.residual, &gradient);
        ScatterVector(columns, lin.columns.colwise().squaredNorm().transpose(), &norms);
      }
    }
    chunk_scalar_[c] = chunk_cost;
    chunk_ok_[c] = ok;
  });
  double total = 0;
  for (int c = 0; c < kNumChunks; ++c) {
    if (!chunk_ok_[c]) return false;
    total += chunk_scalar_[c];
  }
  if (linearize) {
    camera_gradient_.setZero(num_columns_);
    camera_column_norms_.setZero(num_columns_);
    for (int c = 0; c < kNumChunks; ++c) {
      camera_gradient_ += chunk_vector_[c];
      camera_column_norms_ += chunk_norms_[c];
    }
  }
  // The pose residuals, in order, after the observations.
  for (size_t i = 0; i < p.pose_residuals.size(); ++i) {
    const SchurLmPoseResidual& pr = p.pose_residuals[i];
    const double* blocks[1] = {p.poses[pr.pose]};
    double residual = 0;
    double ambient[7];
    double* jacobians[1] = {ambient};
    if (!pr.cost->Evaluate(blocks, &residual, linearize ? jacobians : nullptr)) return false;
    total += residual * residual / 2;
    if (!linearize) continue;
    double plus[12];
    ceres::EigenQuaternionManifold().PlusJacobian(p.poses[pr.pose], plus);
    PoseResidualLinearization& lin = pose_residuals_[i];
    lin.residual = residual;
    lin.jacobian.head<3>() = Eigen::Map<const Eigen::Matrix<double, 1, 4>>(ambient) *
                             Eigen::Map<const Eigen::Matrix<double, 4, 3, Eigen::RowMajor>>(plus);
    lin.jacobian.tail<3>() = Eigen::Map<const RowVector3>(ambient + 4);
    const int column = pose_column_[pr.pose];
    camera_gradient_.segment<6>(column) += lin.jacobian.transpose() * residual;
    camera_column_norms_.segment<6>(column) += lin.jacobian.transpose().cwiseAbs2();
  }
  if (!std::isfinite(total)) return false;
  *cost = total;
  return true;
}

bool SchurLmSolver::ComputeStep(double radius, double* model_cost_change) {
  const SchurLmProblem& p = problem_;
  // D / radius, D the clamped diagonal in scaled units, brought back.
  const auto damping = [&](double column_norm, double scale) {
    const double scaled = std::clamp(column_norm * scale * scale, kMinDiagonal, kMaxDiagonal);
    return scaled / (scale * scale) / radius;
  };
  ParallelFor(kNumChunks, NumThreads(), [&](size_t c) {
    Eigen::MatrixXd& S = chunk_matrix_[c];
    Eigen::VectorXd& b = chunk_vector_[c];
    S.setZero(num_columns_, num_columns_);
    b.setZero(num_columns_);
    bool ok = true;
    std::vector<MatrixC3> W, T;
    for (size_t j = chunk_begin_[c]; j < chunk_begin_[c + 1]; ++j) {
      const size_t begin = point_begin_[j], end = point_begin_[j + 1];
      const bool point_free = !p.point_constant[j];
      if (point_free) {
        Eigen::Matrix3d V = point_normal_[j];
        for (int k = 0; k < 3; ++k) V(k, k) += damping(point_normal_[j](k, k), point_scale_[j][k]);
        const Eigen::LLT<Eigen::Matrix3d> llt(V);
        if (llt.info() != Eigen::Success) {
          ok = false;
          break;
        }
        point_inverse_[j] = llt.solve(Eigen::Matrix3d::Identity());
        W.resize(end - begin);
        T.resize(end - begin);
      }
      for (size_t k = begin; k < end; ++k) {
        const Linearized& lin = linearized_[k];
        const Columns& columns = columns_[k];
        if (columns.size() == 0) continue;
        const MatrixCC U = lin.columns.transpose() * lin.columns;
        Scatter(columns, columns, U, 1.0, &S);
        ScatterVector(columns, lin.columns.transpose() * lin.residual, &b);
        if (!point_free) continue;
        W[k - begin] = lin.columns.transpose() * lin.point;
        T[k - begin] = W[k - begin] * point_inverse_[j];
      }
      if (!point_free) continue;
      for (size_t a = begin; a < end; ++a) {
        const Columns& ca = columns_[a];
        if (ca.size() == 0) continue;
        const MatrixC3& Ta = T[a - begin];
        ScatterVector(ca, -(Ta * point_gradient_[j]), &b);
        for (size_t e = a; e < end; ++e) {
          const Columns& ce = columns_[e];
          if (ce.size() == 0) continue;
          const MatrixCC block = Ta * W[e - begin].transpose();
          Scatter(ca, ce, block, -1.0, &S);
          if (e != a) Scatter(ce, ca, block.transpose(), -1.0, &S);
        }
      }
    }
    chunk_ok_[c] = ok;
  });
  for (int c = 0; c < kNumChunks; ++c) {
    if (!chunk_ok_[c]) return false;
  }
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(num_columns_, num_columns_);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(num_columns_);
  for (int c = 0; c < kNumChunks; ++c) {
    S += chunk_matrix_[c];
    b += chunk_vector_[c];
  }
  for (size_t i = 0; i < p.pose_residuals.size(); ++i) {
    const PoseResidualLinearization& lin = pose_residuals_[i];
    const int column = pose_column_[p.pose_residuals[i].pose];
    S.block<6, 6>(column, column).noalias() += lin.jacobian.transpose() * lin.jacobian;
    b.segment<6>(column) += lin.jacobian.transpose() * lin.residual;
  }
  for (int k = 0; k < num_columns_; ++k) S(k, k) += damping(camera_column_norms_[k], camera_scale_[k]);
  if (num_columns_ > 0) {
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    if (llt.info() != Eigen::Success) return false;
    step_c_ = -llt.solve(b);
    if (!step_c_.allFinite()) return false;
  }
  // Back-substitution, and the linear model's cost change
  // -(r^T J dx + 1/2 |J dx|^2), summed per chunk.
  ParallelFor(kNumChunks, NumThreads(), [&](size_t c) {
    double model = 0;
    std::vector<Eigen::Vector2d> camera_part;
    for (size_t j = chunk_begin_[c]; j < chunk_begin_[c + 1]; ++j) {
      const size_t begin = point_begin_[j], end = point_begin_[j + 1];
      const bool point_free = !p.point_constant[j];
      // J_c dy per observation, used by both the point's step and the model.
      camera_part.resize(end - begin);
      for (size_t k = begin; k < end; ++k) {
        camera_part[k - begin] = columns_[k].size() > 0 ? Eigen::Vector2d(linearized_[k].columns *
                                                                          Gather(columns_[k], step_c_))
                                                        : Eigen::Vector2d::Zero();
      }
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      if (point_free) {
        Eigen::Vector3d q = point_gradient_[j];
        for (size_t k = begin; k < end; ++k) {
          if (columns_[k].size() == 0) continue;
          q.noalias() += linearized_[k].point.transpose() * camera_part[k - begin];
        }
        dp = -(point_inverse_[j] * q);
      }
      step_p_[j] = dp;
      for (size_t k = begin; k < end; ++k) {
        const Linearized& lin = linearized_[k];
        Eigen::Vector2d m = lin.point * dp;
        if (columns_[k].size() > 0) m += camera_part[k - begin];
        model += lin.residual.dot(m) + 0.5 * m.squaredNorm();
      }
    }
    chunk_scalar_[c] = model;
  });
  double model = 0;
  for (int c = 0; c < kNumChunks; ++c) model += chunk_scalar_[c];
  for (size_t i = 0; i < p.pose_residuals.size(); ++i) {
    const PoseResidualLinearization& lin = pose_residuals_[i];
    const double m = lin.jacobian.dot(step_c_.segment<6>(pose_column_[p.pose_residuals[i].pose]));
    model += lin.residual * m + 0.5 * m * m;
  }
  *model_cost_change = -model;
  return std::isfinite(model);
}

template <typename Visit>
void SchurLmSolver::ForEachFreeBlock(Visit&& visit) const {
  const SchurLmProblem& p = problem_;
  for (size_t i = 0; i < p.poses.size(); ++i) {
    if (pose_column_[i] >= 0) visit(p.poses[i], 7);
  }
  for (size_t i = 0; i < p.cameras.size(); ++i) {
    if (camera_column_[i] >= 0) visit(p.cameras[i], camera_num_params_[i]);
  }
  for (size_t j = 0; j < p.points.size(); ++j) {
    if (!p.point_constant[j]) visit(p.points[j], 3);
  }
}

double SchurLmSolver::ApplyStep() {
  const SchurLmProblem& p = problem_;
  saved_.clear();
  ForEachFreeBlock([&](const double* values, int n) { saved_.insert(saved_.end(), values, values + n); });
  for (size_t i = 0; i < p.poses.size(); ++i) {
    if (pose_column_[i] < 0) continue;
    double* pose = p.poses[i];
    double rotation[4];
    ceres::EigenQuaternionManifold().Plus(pose, step_c_.data() + pose_column_[i], rotation);
    std::copy_n(rotation, 4, pose);
    for (int k = 0; k < 3; ++k) pose[4 + k] += step_c_[pose_column_[i] + 3 + k];
  }
  for (size_t i = 0; i < p.cameras.size(); ++i) {
    if (camera_column_[i] < 0) continue;
    const CameraTangent& tangent = p.camera_tangents[i];
    for (size_t t = 0; t < tangent.free.size(); ++t) p.cameras[i][tangent.free[t]] += step_c_[camera_column_[i] + t];
    if (tangent.fy_per_fx != 0) p.cameras[i][1] += tangent.fy_per_fx * step_c_[camera_column_[i]];
  }
  for (size_t j = 0; j < p.points.size(); ++j) {
    if (!p.point_constant[j]) Eigen::Map<Eigen::Vector3d>(p.points[j]) += step_p_[j];
  }
  // |x + step - x| in the values' space (Ceres's step_norm).
  double step_sq = 0;
  const double* before = saved_.data();
  ForEachFreeBlock([&](const double* values, int n) {
    for (int k = 0; k < n; ++k) step_sq += (values[k] - before[k]) * (values[k] - before[k]);
    before += n;
  });
  return std::sqrt(step_sq);
}

void SchurLmSolver::RestoreSaved() {
  const double* next = saved_.data();
  ForEachFreeBlock([&](double* values, int n) {
    std::copy_n(next, n, values);
    next += n;
  });
}

// |x| over the free blocks (Ceres's x_norm, in the values' space).
double SchurLmSolver::StateNorm() const {
  double sq = 0;
  ForEachFreeBlock([&](const double* values, int n) {
    for (int k = 0; k < n; ++k) sq += values[k] * values[k];
  });
  return std::sqrt(sq);
}

double SchurLmSolver::GradientMaxNorm() const {
  double norm = num_columns_ > 0 ? camera_gradient_.lpNorm<Eigen::Infinity>() : 0.0;
  for (size_t j = 0; j < point_gradient_.size(); ++j) {
    if (!problem_.point_constant[j]) norm = std::max(norm, point_gradient_[j].lpNorm<Eigen::Infinity>());
  }
  return norm;
}

void SchurLmSolver::Solve(ceres::Solver::Summary* summary) {
  const Clock::time_point start = Clock::now();
  const SchurLmProblem& p = problem_;
  size_t num_free_points = 0;
  for (size_t j = 0; j < p.points.size(); ++j) num_free_points += p.point_constant[j] ? 0 : 1;
  summary->num_effective_parameters_reduced = num_columns_ + 3 * static_cast<int>(num_free_points);
  summary->iterations.clear();
  double residual_time = 0, jacobian_time = 0, linear_time = 0;
  const auto finish = [&](ceres::TerminationType type, const std::string& message) {
    summary->termination_type = type;
    summary->message = message;
    summary->residual_evaluation_time_in_seconds = residual_time;
    summary->jacobian_evaluation_time_in_seconds = jacobian_time;
    summary->linear_solver_time_in_seconds = linear_time;
    summary->total_time_in_seconds = SecondsSince(start);
  };
  char message[200];

  double cost = 0;
  Clock::time_point t = Clock::now();
  if (!Evaluate(/*linearize=*/true, &cost)) {
    finish(ceres::FAILURE, "Residual and Jacobian evaluation failed.");
    return;
  }
  jacobian_time += SecondsSince(t);
  summary->initial_cost = cost;
  summary->final_cost = cost;
  camera_scale_ = (1.0 + camera_column_norms_.array().sqrt()).inverse().matrix();
  point_scale_.resize(p.points.size());
  for (size_t j = 0; j < p.points.size(); ++j) {
    point_scale_[j] = (1.0 + point_normal_[j].diagonal().array().sqrt()).inverse().matrix();
  }

  if (summary->num_effective_parameters_reduced == 0) {
    finish(ceres::CONVERGENCE, "No non-constant parameter blocks found.");
    return;
  }

  double radius = options_.initial_trust_region_radius;
  double decrease_factor = 2;
  int consecutive_invalid = 0;
  ceres::IterationSummary it;
  it.iteration = 0;
  it.cost = cost;
  it.gradient_max_norm = GradientMaxNorm();
  it.trust_region_radius = radius;
  it.cumulative_time_in_seconds = SecondsSince(start);
  // After each iteration: record, call back, and check the limits Ceres
  // checks there. True to go on.
  const auto finalize = [&]() {
    it.trust_region_radius = radius;
    it.cumulative_time_in_seconds = SecondsSince(start);
    summary->iterations.push_back(it);
    summary->final_cost = cost;
    for (ceres::IterationCallback* callback : options_.callbacks) {
      const ceres::CallbackReturnType r = (*callback)(it);
      if (r == ceres::SOLVER_TERMINATE_SUCCESSFULLY) {
        finish(ceres::USER_SUCCESS, "User callback returned SOLVER_TERMINATE_SUCCESSFULLY.");
        return false;
      }
      if (r == ceres::SOLVER_ABORT) {
        finish(ceres::USER_FAILURE, "User callback returned SOLVER_ABORT.");
        return false;
      }
    }
    if (it.iteration >= options_.max_num_iterations) {
      std::snprintf(message, sizeof(message), "Maximum number of iterations reached. Number of iterations: %d.",
                    it.iteration);
      finish(ceres::NO_CONVERGENCE, message);
      return false;
    }
    if ((it.iteration == 0 || it.step_is_successful) && it.gradient_max_norm <= options_.gradient_tolerance) {
      std::snprintf(message, sizeof(message), "Gradient tolerance reached. Gradient max norm: %e <= %e",
                    it.gradient_max_norm, options_.gradient_tolerance);
      finish(ceres::CONVERGENCE, message);
      return false;
    }
    if (radius < kMinTrustRegionRadius) {
      std::snprintf(message, sizeof(message), "Minimum trust region radius reached. Trust region radius: %e <= %e",
                    radius, kMinTrustRegionRadius);
      finish(ceres::CONVERGENCE, message);
      return false;
    }
    return true;
  };

  while (finalize()) {
    const int iteration = it.iteration + 1;
    it = ceres::IterationSummary();
    it.iteration = iteration;
    it.cost = cost;
    it.gradient_max_norm = summary->iterations.back().gradient_max_norm;
    double model_cost_change = 0;
    t = Clock::now();
    it.step_is_valid = ComputeStep(radius, &model_cost_change) && model_cost_change > 0;
    linear_time += SecondsSince(t);
    if (!it.step_is_valid) {
      if (++consecutive_invalid > kMaxConsecutiveInvalidSteps) {
        std::snprintf(message, sizeof(message),
                      "Number of consecutive invalid steps more than Solver::Options::"
                      "max_num_consecutive_invalid_steps: %d",
                      kMaxConsecutiveInvalidSteps);
        finish(ceres::FAILURE, message);
        return;
      }
      radius /= decrease_factor;
      decrease_factor *= 2;
      continue;
    }
    consecutive_invalid = 0;
    const double x_norm = StateNorm();
    const double step_norm = ApplyStep();
    it.step_norm = step_norm;
    double candidate_cost = std::numeric_limits<double>::max();
    t = Clock::now();
    if (!Evaluate(/*linearize=*/false, &candidate_cost)) candidate_cost = std::numeric_limits<double>::max();
    residual_time += SecondsSince(t);
    const double step_tolerance = options_.parameter_tolerance * (x_norm + options_.parameter_tolerance);
    if (step_norm <= step_tolerance) {
      RestoreSaved();
      std::snprintf(message, sizeof(message), "Parameter tolerance reached. Relative step_norm: %e <= %e.",
                    step_norm / (x_norm + options_.parameter_tolerance), options_.parameter_tolerance);
      finish(ceres::CONVERGENCE, message);
      return;
    }
    it.cost_change = cost - candidate_cost;
    if (it.cost_change == 0) {
      RestoreSaved();
      finish(ceres::CONVERGENCE, "Function tolerance reached. |cost_change|/cost: 0.000000e+00 <= 0.000000e+00");
      return;
    }
    it.relative_decrease = it.cost_change / model_cost_change;
    it.step_is_successful = it.relative_decrease > kMinRelativeDecrease;
    if (!it.step_is_successful) {
      RestoreSaved();
      radius /= decrease_factor;
      decrease_factor *= 2;
      continue;
    }
    t = Clock::now();
    double new_cost = 0;
    if (!Evaluate(/*linearize=*/true, &new_cost)) {
      finish(ceres::FAILURE, "Residual and Jacobian evaluation failed.");
      return;
    }
    jacobian_time += SecondsSince(t);
    cost = new_cost;
    it.cost = cost;
    it.gradient_max_norm = GradientMaxNorm();
    const double q = it.relative_decrease;
    radius = std::min(kMaxTrustRegionRadius, radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * q - 1.0, 3)));
    decrease_factor = 2;
  }
}

}  // namespace

void SolveSchurLm(const SchurLmOptions& options, SchurLmProblem* problem, ceres::Solver::Summary* summary) {
  SchurLmSolver(options, problem).Solve(summary);
}

}  // namespace mvg
