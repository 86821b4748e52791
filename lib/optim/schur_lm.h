// Levenberg-Marquardt for bundle adjustment with the points eliminated
// (Schur complement) and the reduced camera system solved densely: the
// minimizer behind BundleMinimizer::kSchurLm (bundle_adjustment.h), for the
// mapper's problems of up to a few dozen images. It is internal to lib/optim;
// BundleAdjust builds its problem.
//
// It minimizes 1/2 sum rho(|w_ij r_ij|^2) + 1/2 sum r_g^2 over the free poses
// (rotation x y z w and translation, moved by Ceres's EigenQuaternionManifold
// on the rotation), points and free camera parameters, r_ij the residual of
// BundleReprojectionWithJacobians, w_ij its observation's weight, and r_g
// extra residuals on single poses (the scale gauge). Each iteration follows Ceres 2.1's trust-region minimizer
// with LEVENBERG_MARQUARDT, DENSE_SCHUR and Jacobi scaling in what it
// computes:
//   - the robust loss enters through Ceres's Corrector (Triggs et al.,
//     "Bundle Adjustment -- A Modern Synthesis", 2000, section 4.3);
//   - the step solves (J^T J + D / radius) dx = -J^T r, D = diag(J^T J)
//     clamped to [1e-6, 1e32] in the units of the first iteration's Jacobi
//     scaling, by eliminating each point's 3x3 block and factoring the
//     reduced camera matrix (Cholesky);
//   - a step is taken when the cost fell by more than 1e-3 of the decrease
//     the linear model predicts, and the radius follows Ceres's rule (grown by
//     1 / max(1/3, 1 - (2 q - 1)^3) after a step of quality q, halved, then
//     quartered, ... after rejections);
//   - it stops at the iteration limit, at a step shorter than
//     parameter_tolerance (|x| + parameter_tolerance), at a gradient whose
//     largest tangent entry is at most gradient_tolerance, at an unchanged
//     cost, or when a callback asks (USER_SUCCESS), as Ceres does.
// It reports through ceres::IterationSummary and ceres::Solver::Summary, so
// the callbacks and the report code are the same for both minimizers.
//
// Determinism: the points are split into a fixed number of chunks (by
// observation count, independent of the thread count); each chunk sums its
// own terms in point order and the chunks' sums are added in chunk order. So
// the result is byte-identical for any num_threads, which only decides how
// many chunks run at once. Ceres cannot do this: its threaded Schur
// eliminator adds into the reduced matrix in scheduling order.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <vector>

#include "lib/camera/models.h"
#include "lib/optim/camera_manifold.h"

namespace mvg {

struct SchurLmObservation {
  Eigen::Vector2d xy;
  int pose = 0;    // Index into SchurLmProblem::poses.
  int point = 0;   // Index into SchurLmProblem::points.
  int camera = 0;  // Index into SchurLmProblem::cameras.
  double weight = 1;  // The residual (and its Jacobian) is multiplied by it.
};

// A residual on one pose's 7 values (rotation x y z w, translation).
struct SchurLmPoseResidual {
  const ceres::CostFunction* cost = nullptr;  // One parameter block of 7.
  int pose = 0;
};

// The blocks point into the caller's buffer, which the solve updates after
// every iteration (Ceres's update_state_every_iteration), so callbacks see
// the current iterate.
struct SchurLmProblem {
  std::vector<double*> poses;  // 7 values each.
  std::vector<bool> pose_constant;
  std::vector<double*> points;  // 3 values each.
  std::vector<bool> point_constant;
  std::vector<double*> cameras;
  std::vector<CameraModelId> camera_models;
  // Per camera, the parameters that move (none: the camera is constant),
  // with fy tied to fx where CameraTangent says so.
  std::vector<CameraTangent> camera_tangents;
  // Grouped by point (a point's observations are contiguous), in the order
  // the sums run.
  std::vector<SchurLmObservation> observations;
  std::vector<SchurLmPoseResidual> pose_residuals;  // On free poses only.
  const ceres::LossFunction* loss = nullptr;         // nullptr: squared error.
};

struct SchurLmOptions {
  int max_num_iterations = 100;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  double initial_trust_region_radius = 1e4;
  int num_threads = 1;  // 0: every core. The result does not depend on it.
  std::vector<ceres::IterationCallback*> callbacks;
};

// Fills termination_type, message, initial_cost, final_cost, iterations,
// num_effective_parameters_reduced and the time fields of the summary.
void SolveSchurLm(const SchurLmOptions& options, SchurLmProblem* problem, ceres::Solver::Summary* summary);

}  // namespace mvg
