// Bundle adjustment: Levenberg-Marquardt (Ceres) over the poses, points and
// camera parameters of a Reconstruction,
//
//   min  sum_obs rho(|ImgFromCam(camera_i, cam_from_world_i * X_j) - x_ij|^2)
//
// over every observation x_ij of a point3D X_j in image i (pixels, COLMAP's
// convention), rho the robust loss. Ceres's cost is 1/2 of the sum, which
// with the trivial loss is BAL's cost. As in COLMAP and the BAL reference
// solver, a perspective camera divides by the depth whatever its sign, so an
// observation of a point behind its camera keeps a finite, smooth residual
// (the point is mirrored through the centre) instead of failing the solve;
// FilterObservations removes such observations when asked.
//
// The gauge: with poses and points refined and fewer than two images fixed,
// the problem is invariant under a similarity of the world (Triggs et al.,
// "Bundle Adjustment -- A Modern Synthesis", 2000, section 9). The first
// image (lowest id, or the one fixed image) is then held fixed, and the
// distance from its centre to a second image's (the one sharing most points
// with it) is held at its initial value by a residual that is zero at every
// minimum (see ScaleGaugeCost in the .cc). COLMAP fixes the same freedoms
// with a constant translation coordinate instead.
#pragma once

#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "lib/optim/camera_manifold.h"
#include "lib/scene/reconstruction.h"

namespace mvg {

enum class BundleLoss { kTrivial, kHuber, kCauchy, kSoftL1 };
enum class BundleLinearSolver { kAuto, kDenseSchur, kSparseSchur, kIterativeSchur };
enum class BundlePreconditioner { kSchurJacobi, kClusterJacobi };
// Ceres's trust-region solver, or our Levenberg-Marquardt with a dense
// reduced camera system (lib/optim/schur_lm.h), which follows Ceres's steps
// and stopping rules, skips building a ceres::Problem, and runs on
// num_threads threads with a result independent of their number.
enum class BundleMinimizer { kCeres, kSchurLm };

// "trivial", "huber", ... and back; nullopt-like false for an unknown name.
std::string BundleLossName(BundleLoss loss);
bool BundleLossFromName(const std::string& name, BundleLoss* loss);
std::string BundleLinearSolverName(BundleLinearSolver solver);
bool BundleLinearSolverFromName(const std::string& name, BundleLinearSolver* solver);
std::string BundleMinimizerName(BundleMinimizer minimizer);
bool BundleMinimizerFromName(const std::string& name, BundleMinimizer* minimizer);

struct BundleAdjustmentOptions {
  BundleLoss loss = BundleLoss::kTrivial;
  double loss_scale_px = 1.0;  // Residual norm where the robust loss bends.

  bool refine_poses = true;
  bool refine_points = true;
  CameraRefinement refine_cameras;                   // For every camera...
  std::map<camera_t, CameraRefinement> per_camera;   // ...unless overridden here.
  std::set<image_t> fixed_image_ids;                 // Poses held constant.
  std::set<point3D_t> fixed_point3D_ids;             // Points held constant.

  // Local adjustment (for the mapper): when non-empty, only these images'
  // poses and the points they observe are free; every other image that sees
  // one of those points enters with its pose held constant (its camera too
  // unless one of the local images shares it); points not seen by a local
  // image are left out. The gauge is then fixed by the constant neighbours.
  std::set<image_t> local_image_ids;

  // kAuto: DENSE_SCHUR up to kMaxDenseImages images, SPARSE_SCHUR (SuiteSparse)
  // up to kMaxSparseImages, ITERATIVE_SCHUR beyond. COLMAP switches to the
  // iterative solver at 1000 images; on a generated 5000-image survey
  // (1.29M observations) SPARSE_SCHUR took 7 s per iteration against 38 s
  // for ITERATIVE_SCHUR with Schur-Jacobi, and ended lower, for 15% more
  // memory (docs/bundle.md), hence 5000.
  BundleLinearSolver linear_solver = BundleLinearSolver::kAuto;
  BundlePreconditioner preconditioner = BundlePreconditioner::kSchurJacobi;
  static constexpr size_t kMaxDenseImages = 50;
  static constexpr size_t kMaxSparseImages = 5000;

  // Per-observation weights, for keypoints of unequal precision: when set,
  // the residual of point2D k of image i is multiplied by
  // (*point2D_weights).at(i)[k] (1 where the map has no entry), so that the
  // solve is the maximum-likelihood estimate for a position error of sigma_0
  // / weight px. The loss's scale applies to the weighted residual; the
  // reported RMS and Point3D::error stay unweighted pixels. The map must
  // outlive the call. The mapper weights by 1 / keypoint scale
  // (IncrementalMapperOptions::weight_by_keypoint_scale).
  const std::map<image_t, std::vector<double>>* point2D_weights = nullptr;

  // kSchurLm takes problems of up to kMaxSchurLmImages images with kAuto
  // (any size with kDenseSchur; never with the sparse or iterative solvers,
  // which go to Ceres). Its reduced camera system is dense, and each of its 8
  // fixed chunks of points sums into its own copy: at 200 images of 6 + 4
  // columns that is 9 x 32 MB, and the dense Cholesky of 2000 columns about
  // 3e9 flops an iteration, where Ceres's sparse Schur solver takes over.
  BundleMinimizer minimizer = BundleMinimizer::kCeres;
  static constexpr size_t kMaxSchurLmImages = 200;

  // Threads for Ceres, used only when `deterministic` is false: Ceres's
  // parallel reductions are not order-stable (see BundleAdjust). kSchurLm
  // always uses them: its sums are fixed per chunk of points.
  int num_threads = 1;
  bool deterministic = true;
  int max_num_iterations = 100;
  // Stop when the cost after a step fell or is predicted to fall at the next
  // step by at most this times its value: Ceres's cost from 1e-8 up, below
  // it the cost evaluated with a compensated sum (terms in double, or in long
  // double as EvaluateBundleCost below 1e-12). Unlike Ceres's test on its
  // double sums, this works down to ~1e-16: COLMAP's bundle_adjuster
  // (tolerances 0, i.e. until the cost stops changing in double) is matched
  // at 1e-16 (docs/bundle.md).
  double function_tolerance = 1e-10;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-10;
  int max_linear_solver_iterations = 200;  // ITERATIVE_SCHUR only.
  // Levenberg-Marquardt's first trust region (1 / damping), Ceres's and
  // COLMAP's default.
  double initial_trust_region_radius = 1e4;
  // BundleReprojectionAnalyticCost, or autodiff of ReprojectionErrorCost
  // (same values; for the benchmark and the tests).
  bool analytic_jacobians = true;
  // The report's initial and final costs evaluated as EvaluateBundleCost
  // does (terms in long double), or with double terms (the mapper, which only
  // logs them: two long-double evaluations cost about 3% of its run).
  bool extended_precision_report = true;
  // ValidateForBundleAdjustment before the solve (an invalid model is then
  // reported, not adjusted). The mapper, which keeps its model consistent and
  // checks it once as it closes it, turns it off: 29 checks of the whole
  // model were 2% of its run on a 30-view orbit.
  bool validate_input = true;

  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
  // The refinement of camera `camera_id` (per_camera entry or the default).
  CameraRefinement RefinementOf(camera_t camera_id) const;
  // The weight of an observation (point2D_weights, or 1).
  double WeightOf(image_t image_id, point2D_t point2D_idx) const;
};

struct BundleIteration {
  int iteration = 0;
  double cost = 0;            // Ceres's cost (gauge residuals included), after the step.
  double cost_change = 0;
  double gradient_max_norm = 0;
  double step_norm = 0;
  double trust_region_radius = 0;
  bool step_accepted = false;
  double time_s = 0;          // Since the start of the solve.
};

struct BundleAdjustmentReport {
  bool success = false;       // A usable solution was written back.
  bool converged = false;     // A tolerance was met (not the iteration limit).
  std::string termination;    // "convergence", "no_convergence", "failure", "invalid_input".
  std::string message;        // Ceres's or ours.
  std::string linear_solver;  // "dense_schur", "sparse_schur", "iterative_schur".
  std::string minimizer;      // "ceres", "schur_lm": the one that ran.
  // 1/2 sum rho(|w r|^2) over the observations in the problem at the values
  // read and written (the gauge residuals excluded; w the point2D_weights,
  // 1 without), evaluated as EvaluateBundleCost does: comparable between
  // models to the last digit.
  double initial_cost = 0;
  double final_cost = 0;
  double initial_rms_px = 0;  // sqrt(mean |r|^2) over the observations in the problem.
  double final_rms_px = 0;
  int num_iterations = 0;     // Ceres's iterations, the initial evaluation excluded.
  double time_s = 0;          // Wall time of the whole call.
  // Ceres's split of its time: preprocessing, residual and Jacobian
  // evaluation, linear solver.
  double preprocessor_time_s = 0;
  double residual_time_s = 0;
  double jacobian_time_s = 0;
  double linear_solver_time_s = 0;
  size_t num_images = 0;      // In the problem (free or constant).
  size_t num_points3D = 0;
  size_t num_observations = 0;
  size_t num_observations_behind_camera = 0;  // At the start.
  size_t num_parameters = 0;  // Free (tangent-space) parameters.
  std::vector<BundleIteration> iterations;
};

// Empty when `reconstruction` can be adjusted, else the first problem: any
// Reconstruction::Check() message, a point3D seen by fewer than two images,
// a camera of a model without a cost function.
std::string ValidateForBundleAdjustment(const Reconstruction& reconstruction);

// Refines `reconstruction` in place. On invalid input or a Ceres failure it
// returns success = false and leaves the reconstruction untouched; otherwise
// the best parameters found are written back (for NO_CONVERGENCE too: the
// LM iterate never costs more than the start) and Point3D::error updated.
// `callback`, if given, is called after every iteration from the solving
// thread. Programmer errors (options.Check()) throw.
//
// Determinism: with options.deterministic (the default) the same input gives
// byte-identical output whatever num_threads, because Ceres then runs on one
// thread: its multithreaded evaluation and Schur elimination sum per-thread
// partial results in a scheduling-dependent order, so two runs with 2 threads
// already differ in the last digits. With deterministic = false Ceres gets
// num_threads and results vary in the last bits.
BundleAdjustmentReport BundleAdjust(const BundleAdjustmentOptions& options, Reconstruction* reconstruction,
                                    const std::function<void(const BundleIteration&)>& callback = nullptr);

// The cost of a model: 1/2 sum rho(|r|^2) over every observation of every
// point3D, and the RMS of |r| in pixels, with the residuals of
// BundleAdjust (mirrored behind the camera) computed in long double from the
// model's values (each rotation normalized) and summed with compensation.
// Its rounding error is far below a double's last digit, so it does not
// depend on the order of the terms and ranks two models at the same optimum
// by their parameters, where Ceres's double sums of 10^4 terms are noisy at
// about 1e-14 relative. BundleAdjustmentReport's costs are this evaluator's.
// (Where long double is double, as on MSVC or ARM64 macOS, it is only as good
// as the compensated double sum.)
struct BundleCost {
  double cost = 0;
  double rms_px = 0;
  size_t num_observations = 0;
};
BundleCost EvaluateBundleCost(const Reconstruction& reconstruction, BundleLoss loss = BundleLoss::kTrivial,
                              double loss_scale_px = 1.0);

// Removes every observation whose reprojection error exceeds max_error_px
// or whose point is behind the camera, then every point3D left with fewer
// than two observations. Returns the number of observations removed (the
// observations of deleted points included); `num_points_removed` if given.
size_t FilterObservations(double max_error_px, Reconstruction* reconstruction,
                          size_t* num_points_removed = nullptr);

}  // namespace mvg
