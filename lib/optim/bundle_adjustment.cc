#include "lib/optim/bundle_adjustment.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <utility>

#include "lib/optim/cost_functions.h"
#include "lib/optim/schur_lm.h"

namespace mvg {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The parameter blocks of one problem: copies of the reconstruction's values
// (so that a failed solve leaves it untouched) in one buffer, points (id
// order), then poses (rotation x y z w, translation), then cameras. Ceres
// orders the blocks of an elimination group by address, so their addresses
// must increase in id order, whatever the allocator does, for its sums (and
// so the result) to depend on the input only.
//
// With `image_blocks` (every camera belongs to one image; UseImageBlocks),
// each image is one block instead: rotation, translation and its camera's
// params side by side, `rotation` pointing at the block, `translation` and
// the camera's entry of `cameras` into it. With `pose_blocks` (the analytic
// cost, cameras shared) each pose is one block of 7, `rotation` pointing at
// it and `translation` into it.
struct PoseBlock {
  double* rotation = nullptr;
  double* translation = nullptr;
  bool constant = false;
};

struct BundleProblem {
  std::vector<double> storage;
  std::map<image_t, PoseBlock> poses;
  std::map<point3D_t, double*> points;
  std::map<camera_t, double*> cameras;
  std::set<camera_t> free_cameras;  // Used by at least one free image.
  bool image_blocks = false;
  bool pose_blocks = false;
};

ceres::CostFunction* CreateBundleCost(CameraModelId model_id, const Eigen::Vector2d& xy, bool analytic,
                                      const BundleProblem& bundle) {
  ceres::CostFunction* cost = nullptr;
  VisitCameraModel(model_id, [&](auto model) {
    using Model = decltype(model);
    if (bundle.image_blocks) {
      cost = new BundleImageBlockAnalyticCost<Model>(xy);
    } else if (bundle.pose_blocks) {
      cost = new BundlePoseBlockAnalyticCost<Model>(xy);
    } else if (analytic) {
      cost = new BundleReprojectionAnalyticCost<Model>(xy);
    } else {
      cost = ReprojectionErrorCost<Model, /*kMirrorBehind=*/true>::Create(xy);
    }
  });
  return cost;
}

// A cost function's residuals and Jacobians times a weight (an observation
// of BundleAdjustmentOptions::point2D_weights); owns the inner cost.
class WeightedCost : public ceres::CostFunction {
 public:
  WeightedCost(ceres::CostFunction* cost, double weight) : cost_(cost), weight_(weight) {
    set_num_residuals(cost->num_residuals());
    *mutable_parameter_block_sizes() = cost->parameter_block_sizes();
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    if (!cost_->Evaluate(parameters, residuals, jacobians)) return false;
    const int num_residuals = this->num_residuals();
    for (int k = 0; k < num_residuals; ++k) residuals[k] *= weight_;
    if (jacobians == nullptr) return true;
    for (size_t block = 0; block < parameter_block_sizes().size(); ++block) {
      if (jacobians[block] == nullptr) continue;
      const int size = num_residuals * parameter_block_sizes()[block];
      for (int k = 0; k < size; ++k) jacobians[block][k] *= weight_;
    }
    return true;
  }

 private:
  std::unique_ptr<ceres::CostFunction> cost_;
  double weight_;
};

// The bundle-adjustment residual in doubles (mirrored behind the camera);
// false where the cost function fails.
bool BundleResidual(CameraModelId model_id, const double* params, const double* rotation,
                    const double* translation, const double* point3D, const Eigen::Vector2d& xy,
                    double* residuals) {
  bool ok = false;
  VisitCameraModel(model_id, [&](auto model) {
    ok = ReprojectionErrorCost<decltype(model), true>(xy)(rotation, translation, point3D, params, residuals);
  });
  return ok;
}

ceres::LossFunction* CreateLoss(BundleLoss loss, double scale) {
  switch (loss) {
    case BundleLoss::kTrivial: return nullptr;
    case BundleLoss::kHuber: return new ceres::HuberLoss(scale);
    case BundleLoss::kCauchy: return new ceres::CauchyLoss(scale);
    case BundleLoss::kSoftL1: return new ceres::SoftLOneLoss(scale);
  }
  return nullptr;
}

// Which images and points enter the problem, and which images are constant.
void SelectBlocks(const BundleAdjustmentOptions& options, const Reconstruction& reconstruction,
                  BundleProblem* problem) {
  auto add_image = [&](image_t image_id, bool constant) {
    const Image& image = reconstruction.images.at(image_id);
    PoseBlock& block = problem->poses[image_id];
    block.constant = constant || !options.refine_poses || options.fixed_image_ids.count(image_id) > 0;
    problem->cameras.emplace(image.camera_id, nullptr);
    if (!constant) problem->free_cameras.insert(image.camera_id);
  };
  if (options.local_image_ids.empty()) {
    for (const auto& [image_id, image] : reconstruction.images) add_image(image_id, false);
    for (const auto& [point3D_id, point3D] : reconstruction.points3D) {
      problem->points.emplace(point3D_id, nullptr);
    }
    return;
  }
  for (const image_t image_id : options.local_image_ids) {
    if (reconstruction.images.count(image_id) > 0) add_image(image_id, false);
  }
  std::set<image_t> neighbours;
  for (const image_t image_id : options.local_image_ids) {
    const auto it = reconstruction.images.find(image_id);
    if (it == reconstruction.images.end()) continue;
    for (const Point2D& point2D : it->second.points2D) {
      if (!point2D.HasPoint3D()) continue;
      const Point3D& point3D = reconstruction.points3D.at(point2D.point3D_id);
      problem->points.emplace(point2D.point3D_id, nullptr);
      for (const TrackElement& element : point3D.track) {
        if (options.local_image_ids.count(element.image_id) == 0) neighbours.insert(element.image_id);
      }
    }
  }
  for (const image_t image_id : neighbours) add_image(image_id, true);
}

// Allocates the buffer of the blocks SelectBlocks chose and copies the values in.
void PackBlocks(const Reconstruction& reconstruction, BundleProblem* problem) {
  size_t size = 3 * problem->points.size() + 7 * problem->poses.size();
  for (const auto& [camera_id, params] : problem->cameras) size += reconstruction.cameras.at(camera_id).params.size();
  problem->storage.assign(size, 0.0);
  double* next = problem->storage.data();
  for (auto& [point3D_id, xyz] : problem->points) {
    xyz = next;
    std::copy_n(reconstruction.points3D.at(point3D_id).xyz.data(), 3, xyz);
    next += 3;
  }
  for (auto& [image_id, block] : problem->poses) {
    const Image& image = reconstruction.images.at(image_id);
    block.rotation = next;
    block.translation = next + 4;
    std::copy_n(image.cam_from_world.rotation.normalized().coeffs().data(), 4, block.rotation);
    std::copy_n(image.cam_from_world.translation.data(), 3, block.translation);
    next += 7;
    if (problem->image_blocks) {
      const std::vector<double>& values = reconstruction.cameras.at(image.camera_id).params;
      problem->cameras.at(image.camera_id) = next;
      std::copy(values.begin(), values.end(), next);
      next += values.size();
    }
  }
  if (problem->image_blocks) return;
  for (auto& [camera_id, params] : problem->cameras) {
    const std::vector<double>& values = reconstruction.cameras.at(camera_id).params;
    params = next;
    std::copy(values.begin(), values.end(), params);
    next += values.size();
  }
}

// Number of points images a and b both observe.
size_t NumSharedPoints(const Reconstruction& reconstruction, image_t a, image_t b) {
  size_t count = 0;
  for (const Point2D& point2D : reconstruction.images.at(a).points2D) {
    if (!point2D.HasPoint3D()) continue;
    for (const TrackElement& element : reconstruction.points3D.at(point2D.point3D_id).track) {
      if (element.image_id == b) {
        ++count;
        break;
      }
    }
  }
  return count;
}

// r = kWeight (|c_2 - c_1| / d_0 - 1), c_2 = -R(q)^T t the centre of the
// second image, c_1 and d_0 = |c_2 - c_1| at the start fixed: the scale
// gauge. Blocks: [0] rotation (4, x y z w), [1] translation (3) of the second
// image. As the reprojection cost is invariant under scaling the world about
// c_1 (the first pose being constant), this residual is zero at every
// minimum and so pins the scale without moving the optimum; kWeight only
// conditions the normal equations (0.1% of the baseline costs as much as a
// 1.4 px reprojection error). A residual rather than a SubsetManifold on one
// translation coordinate keeps every camera block's tangent size equal,
// which lets Ceres use its fixed-size Schur eliminator (measured: half the
// linear solver time on ladybug-49-1800).
struct ScaleGaugeCost {
  static constexpr double kWeight = 1e3;
  ScaleGaugeCost(const Eigen::Vector3d& center1, double distance) : center1_(center1), distance_(distance) {}

  template <typename T>
  bool operator()(const T* rotation, const T* translation, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(rotation);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(translation);
    const Eigen::Matrix<T, 3, 1> center2 = -(q.conjugate() * t);
    residual[0] = T(kWeight) * ((center2 - center1_.cast<T>()).norm() / T(distance_) - T(1));
    return true;
  }

 private:
  Eigen::Vector3d center1_;
  double distance_;
};

// ScaleGaugeCost on a pose block (rotation, translation).
struct PoseBlockScaleGaugeCost {
  ScaleGaugeCost cost;
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    return cost(pose, pose + 4, residual);
  }
};

// ScaleGaugeCost on an image block (rotation, translation, camera params).
struct ImageBlockScaleGaugeCost {
  ScaleGaugeCost cost;
  template <typename T>
  bool operator()(T const* const* blocks, T* residual) const {
    return cost(blocks[0], blocks[0] + 4, residual);
  }
};

// r = kWeight [2 sign(w) vec(q_0^-1 q), t - t_0] on an image block, q_0 and
// t_0 the start: holds the first image of an image-block problem where it
// started. Like ScaleGaugeCost it is zero at every minimum (the reprojection
// cost is invariant under the rigid motion it pins); it stands in for a
// constant pose, which would leave that image's block with a smaller
// tangent space than the others' and so cost Ceres its fixed-size Schur
// eliminator.
struct PoseGaugeCost {
  static constexpr double kWeight = 1e3;
  PoseGaugeCost(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : rotation_(rotation), translation_(translation) {}

  template <typename T>
  bool operator()(T const* const* blocks, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(blocks[0]);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(blocks[0] + 4);
    const Eigen::Quaternion<T> delta = rotation_.conjugate().cast<T>() * q;
    const T sign = delta.w() < T(0) ? T(-2 * kWeight) : T(2 * kWeight);
    for (int k = 0; k < 3; ++k) {
      residual[k] = sign * delta.vec()[k];
      residual[3 + k] = T(kWeight) * (t[k] - T(translation_[k]));
    }
    return true;
  }

 private:
  Eigen::Quaterniond rotation_;
  Eigen::Vector3d translation_;
};

template <typename Functor>
ceres::CostFunction* ImageBlockGaugeCost(Functor* functor, int block_size, int num_residuals) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<Functor, 10>(functor);
  cost->AddParameterBlock(block_size);
  cost->SetNumResiduals(num_residuals);
  return cost;
}

// The similarity gauge (see the header): the first image, held fixed, and a
// second whose distance from it ScaleGaugeCost holds.
struct Gauge {
  image_t first = kInvalidImageId;
  bool hold_first_by_residual = false;  // Image blocks: PoseGaugeCost instead of a constant block.
  image_t second = kInvalidImageId;
  Eigen::Vector3d center1 = Eigen::Vector3d::Zero();
  double distance = 0;
};

// Chooses the gauge and marks the first pose constant (image blocks: leaves
// it to a PoseGaugeCost). No image when the gauge is fixed otherwise.
Gauge ChooseGauge(const BundleAdjustmentOptions& options, const Reconstruction& reconstruction,
                  BundleProblem* bundle) {
  Gauge gauge;
  if (!options.refine_poses || !options.refine_points || !options.local_image_ids.empty()) return gauge;
  if (bundle->poses.size() < 2) return gauge;
  std::vector<image_t> fixed;
  for (const auto& [image_id, block] : bundle->poses) {
    if (block.constant) fixed.push_back(image_id);
  }
  if (fixed.size() >= 2) return gauge;
  const image_t first = fixed.empty() ? bundle->poses.begin()->first : fixed.front();
  gauge.first = first;
  if (!bundle->image_blocks) {
    bundle->poses.at(first).constant = true;
  } else {
    gauge.hold_first_by_residual = fixed.empty();
  }
  // The second image: the one sharing most points with the first (lowest id
  // on ties) at a nonzero distance from it.
  gauge.center1 = reconstruction.images.at(first).CenterInWorld();
  size_t best_shared = 0;
  for (const auto& [image_id, block] : bundle->poses) {
    if (image_id == first) continue;
    if (!((reconstruction.images.at(image_id).CenterInWorld() - gauge.center1).norm() > 0)) continue;
    const size_t shared = NumSharedPoints(reconstruction, first, image_id);
    if (gauge.second == kInvalidImageId || shared > best_shared) {
      gauge.second = image_id;
      best_shared = shared;
    }
  }
  if (gauge.second != kInvalidImageId) {
    gauge.distance = (reconstruction.images.at(gauge.second).CenterInWorld() - gauge.center1).norm();
  }
  return gauge;
}

// The scale gauge's cost on a pose block (bundle.pose_blocks).
ceres::CostFunction* PoseBlockGaugeCost(const Gauge& gauge) {
  return new ceres::AutoDiffCostFunction<PoseBlockScaleGaugeCost, 1, 7>(
      new PoseBlockScaleGaugeCost{ScaleGaugeCost(gauge.center1, gauge.distance)});
}

// Adds the gauge's residuals to a Ceres problem.
void AddGaugeResiduals(const Gauge& gauge, const Reconstruction& reconstruction, const BundleProblem& bundle,
                       ceres::Problem* problem) {
  const auto block_size = [&](image_t image_id) {
    return 7 + static_cast<int>(reconstruction.cameras.at(reconstruction.images.at(image_id).camera_id).params.size());
  };
  if (gauge.hold_first_by_residual) {
    const Rigid3d& cam_from_world = reconstruction.images.at(gauge.first).cam_from_world;
    problem->AddResidualBlock(
        ImageBlockGaugeCost(new PoseGaugeCost(cam_from_world.rotation.normalized(), cam_from_world.translation),
                            block_size(gauge.first), 6),
        nullptr, bundle.poses.at(gauge.first).rotation);
  }
  if (gauge.second == kInvalidImageId) return;
  const PoseBlock& block = bundle.poses.at(gauge.second);
  const ScaleGaugeCost scale(gauge.center1, gauge.distance);
  if (bundle.image_blocks) {
    problem->AddResidualBlock(
        ImageBlockGaugeCost(new ImageBlockScaleGaugeCost{scale}, block_size(gauge.second), 1), nullptr,
        block.rotation);
  } else if (bundle.pose_blocks) {
    problem->AddResidualBlock(PoseBlockGaugeCost(gauge), nullptr, block.rotation);
  } else {
    problem->AddResidualBlock(new ceres::AutoDiffCostFunction<ScaleGaugeCost, 1, 4, 3>(new ScaleGaugeCost(scale)),
                              nullptr, block.rotation, block.translation);
  }
}

// The parameter indices of a camera that `refinement` does not move on
// their own (a tied fy among them: image blocks are not used then).
std::vector<int> ConstantCameraParams(const Camera& camera, const CameraRefinement& refinement) {
  const std::vector<int> free = CameraTangentOf(camera, refinement).free;
  std::vector<int> constant;
  for (int k = 0; k < static_cast<int>(camera.params.size()); ++k) {
    if (!std::binary_search(free.begin(), free.end(), k)) constant.push_back(k);
  }
  return constant;
}

// One block per image (BundleProblem::image_blocks) when the analytic cost
// is used, poses move, every camera belongs to one image of the problem, and
// no image is held with its camera free (which would split its block).
bool UseImageBlocks(const BundleAdjustmentOptions& options, const Reconstruction& reconstruction,
                    const BundleProblem& bundle) {
  if (!options.analytic_jacobians || !options.refine_poses) return false;
  std::set<camera_t> seen;
  for (const auto& [image_id, block] : bundle.poses) {
    const camera_t camera_id = reconstruction.images.at(image_id).camera_id;
    if (!seen.insert(camera_id).second) return false;
    const Camera& camera = reconstruction.cameras.at(camera_id);
    const CameraTangent tangent = CameraTangentOf(camera, options.RefinementOf(camera_id));
    const bool camera_moves = bundle.free_cameras.count(camera_id) > 0 && !tangent.free.empty();
    if (camera_moves && (tangent.fy_per_fx != 0 || block.constant)) {
      return false;
    }
  }
  return true;
}

// Neumaier's compensated sum in long double: the rounding error of adding
// n terms stays at the last bit of a long double instead of growing with n,
// so the total does not depend on the order of the terms to double precision.
class CompensatedSum {
 public:
  void Add(long double value) {
    const long double sum = sum_ + value;
    compensation_ += std::abs(sum_) >= std::abs(value) ? (sum_ - sum) + value : (value - sum) + sum_;
    sum_ = sum;
  }
  double Value() const { return static_cast<double>(sum_ + compensation_); }

 private:
  long double sum_ = 0;
  long double compensation_ = 0;
};

// The sums of an extended-precision cost evaluation.
struct CostSums {
  CompensatedSum cost;     // 1/2 sum rho(|r|^2).
  CompensatedSum squared;  // sum |r|^2.
  size_t count = 0;

  BundleCost Result() const {
    BundleCost result;
    result.cost = cost.Value();
    result.rms_px = count > 0 ? std::sqrt(squared.Value() / count) : 0;
    result.num_observations = count;
    return result;
  }
};

// Adds one observation's residual, computed in `Real` from the block values
// (rotation x y z w, normalized here; translation; point; camera params), to
// `sums`. Terms in double (CostTolerance at moderate tolerances, the mapper's
// reports) still sum independently of their order: each term's rounding is a
// fixed function of the values, at 1e-16 of the term.
// The residual is multiplied by `weight` for the cost, not for the RMS.
template <typename Real>
void AddObservationCost(CameraModelId model_id, const Eigen::Vector2d& xy, const double* rotation,
                        const double* translation, const double* point3D, const double* params, double weight,
                        const ceres::LossFunction* loss, CostSums* sums) {
  Eigen::Quaternion<Real> q(Eigen::Map<const Eigen::Quaterniond>(rotation).cast<Real>());
  q.coeffs() /= std::sqrt(q.coeffs().squaredNorm());
  const Real t[3] = {translation[0], translation[1], translation[2]};
  const Real xyz[3] = {point3D[0], point3D[1], point3D[2]};
  Real r[2] = {0, 0};
  bool ok = false;
  VisitCameraModel(model_id, [&](auto model) {
    using Model = decltype(model);
    Real camera_params[Model::kNumParams];
    std::copy_n(params, Model::kNumParams, camera_params);
    ok = ReprojectionErrorCost<Model, true>(xy)(q.coeffs().data(), t, xyz, camera_params, r);
  });
  const Real squared = ok ? r[0] * r[0] + r[1] * r[1] : std::numeric_limits<Real>::infinity();
  sums->squared.Add(squared);
  const Real weighted = weight == 1 ? squared : squared * (static_cast<Real>(weight) * static_cast<Real>(weight));
  if (loss == nullptr) {
    sums->cost.Add(weighted / 2);
  } else {
    double rho[3];
    loss->Evaluate(static_cast<double>(weighted), rho);
    sums->cost.Add(static_cast<Real>(rho[0]) / 2);
  }
  ++sums->count;
}

// One observation of the problem: where its values live in the buffer.
struct Observation {
  CameraModelId model_id;
  const Eigen::Vector2d* xy;
  const double* rotation;
  const double* translation;
  const double* point3D;
  const double* params;
  double weight;
};

// Calls visit(point3D_id, xyz, element, pose, image, point2D) for every
// observation of the problem's points by the problem's images, in point id
// order and each track in order: the order of every residual list (and so
// of every floating-point sum over them) depends on the input only.
template <typename Visit>
void ForEachProblemObservation(const Reconstruction& reconstruction, const BundleProblem& bundle, Visit&& visit) {
  for (const auto& [point3D_id, xyz] : bundle.points) {
    for (const TrackElement& element : reconstruction.points3D.at(point3D_id).track) {
      const auto pose = bundle.poses.find(element.image_id);
      if (pose == bundle.poses.end()) continue;
      const Image& image = reconstruction.images.at(element.image_id);
      visit(point3D_id, xyz, element, pose->second, image, image.points2D[element.point2D_idx]);
    }
  }
}

// Counts the problem's size into the report, and the observations behind
// their camera at the start.
void CountObservations(const Reconstruction& reconstruction, const BundleProblem& bundle,
                       BundleAdjustmentReport* report) {
  report->num_observations = 0;
  report->num_observations_behind_camera = 0;
  ForEachProblemObservation(reconstruction, bundle,
                            [&](point3D_t, const double* xyz, const TrackElement&, const PoseBlock& pose,
                                const Image&, const Point2D&) {
                              const Eigen::Map<const Eigen::Quaterniond> q(pose.rotation);
                              const Eigen::Map<const Eigen::Vector3d> t(pose.translation);
                              if ((q * Eigen::Map<const Eigen::Vector3d>(xyz) + t).z() <= 0) {
                                ++report->num_observations_behind_camera;
                              }
                              ++report->num_observations;
                            });
  report->num_images = bundle.poses.size();
  report->num_points3D = bundle.points.size();
}

// The problem's observations, looked up once so that evaluating the cost
// every iteration costs no map lookups.
std::vector<Observation> ProblemObservations(const BundleAdjustmentOptions& options,
                                             const Reconstruction& reconstruction, const BundleProblem& bundle) {
  std::vector<Observation> observations;
  ForEachProblemObservation(reconstruction, bundle,
                            [&](point3D_t, const double* xyz, const TrackElement& element, const PoseBlock& pose,
                                const Image& image, const Point2D& point2D) {
                              observations.push_back({reconstruction.cameras.at(image.camera_id).model_id,
                                                      &point2D.xy, pose.rotation, pose.translation, xyz,
                                                      bundle.cameras.at(image.camera_id),
                                                      options.WeightOf(element.image_id, element.point2D_idx)});
                            });
  return observations;
}

// The cost of the problem's observations at the values in its buffer, each
// term computed in `Real`.
template <typename Real = long double>
BundleCost ProblemCost(const std::vector<Observation>& observations, const ceres::LossFunction* loss) {
  CostSums sums;
  for (const Observation& o : observations) {
    AddObservationCost<Real>(o.model_id, *o.xy, o.rotation, o.translation, o.point3D, o.params, o.weight, loss,
                             &sums);
  }
  return sums.Result();
}

// The stopping rule on the cost, in place of Ceres's function tolerance
// (which compares its double sums, noisy at ~1e-14 relative, so that near
// the optimum it stops or rejects steps on rounding): after each accepted
// step the solve stops when the cost fell, or is predicted to fall at the
// next step, by at most function_tolerance times its value (a rise, from a
// step Ceres accepted on its rounding, also stops it). The cost is Ceres's
// own where the tolerance is far above its noise (the mapper's 1e-5), else
// the problem's evaluated with a compensated sum, independent of the order of
// its terms (ProblemCost, Ceres updating the buffer every iteration): terms in
// double, or below 1e-12 in long double. Keeps a copy of the lowest-cost
// iterate, which the solve returns.
class CostTolerance {
 public:
  static constexpr double kCeresCostTolerance = 1e-8;
  static constexpr double kDoubleTermsTolerance = 1e-12;
  CostTolerance(const std::vector<Observation>& observations, BundleProblem* bundle,
                const ceres::LossFunction* loss, double function_tolerance)
      : observations_(observations), bundle_(bundle), loss_(loss), function_tolerance_(function_tolerance) {}

  // True when the solve should stop after this iteration.
  bool Converged(const ceres::IterationSummary& summary) {
    if (summary.iteration > 0 && !summary.step_is_successful) return false;
    const double cost = function_tolerance_ >= kCeresCostTolerance     ? summary.cost
                        : function_tolerance_ >= kDoubleTermsTolerance ? ProblemCost<double>(observations_, loss_).cost
                                                                       : ProblemCost(observations_, loss_).cost;
    bool converged = false;
    if (summary.iteration > 0 && !(previous_cost_ > 0)) {
      converged = true;  // Zero cost: nothing left to decrease.
    } else if (summary.iteration > 0) {
      const double previous_decrease = relative_decrease_;
      relative_decrease_ = (previous_cost_ - cost) / previous_cost_;
      // The next step's decrease, extrapolated from the last two (LM's tail
      // converges linearly): stopping on it ends where Ceres's own test does,
      // which rejects the step whose decrease falls below the tolerance.
      next_decrease_ = previous_decrease > 0 && relative_decrease_ < previous_decrease
                           ? relative_decrease_ * (relative_decrease_ / previous_decrease)
                           : relative_decrease_;
      converged = next_decrease_ <= function_tolerance_;
    }
    previous_cost_ = cost;
    if (best_.empty() || cost < best_cost_) {
      best_cost_ = cost;
      best_ = bundle_->storage;
    }
    return converged;
  }

  // Puts the lowest-cost iterate seen back into the buffer.
  void RestoreBest() {
    if (!best_.empty()) bundle_->storage = best_;
  }

  // The last step's relative decrease, and the one predicted for the next.
  double relative_decrease() const { return relative_decrease_; }
  double next_decrease() const { return next_decrease_; }

 private:
  const std::vector<Observation>& observations_;
  BundleProblem* bundle_;
  const ceres::LossFunction* loss_;
  double function_tolerance_;
  double previous_cost_ = 0;
  double best_cost_ = 0;
  double relative_decrease_ = 0;
  double next_decrease_ = 0;
  std::vector<double> best_;
};

class IterationRecorder : public ceres::IterationCallback {
 public:
  IterationRecorder(Clock::time_point start, std::vector<BundleIteration>* iterations,
                    const std::function<void(const BundleIteration&)>& callback, CostTolerance* tolerance)
      : start_(start), iterations_(iterations), callback_(callback), tolerance_(tolerance) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    BundleIteration it;
    it.iteration = summary.iteration;
    it.cost = summary.cost;
    it.cost_change = summary.cost_change;
    it.gradient_max_norm = summary.gradient_max_norm;
    it.step_norm = summary.step_norm;
    it.trust_region_radius = summary.trust_region_radius;
    it.step_accepted = summary.step_is_successful;
    it.time_s = SecondsSince(start_);
    iterations_->push_back(it);
    if (callback_) callback_(it);
    return tolerance_->Converged(summary) ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }

 private:
  Clock::time_point start_;
  std::vector<BundleIteration>* iterations_;
  const std::function<void(const BundleIteration&)>& callback_;
  CostTolerance* tolerance_;
};

BundleLinearSolver ChooseLinearSolver(const BundleAdjustmentOptions& options, size_t num_images) {
  if (options.linear_solver != BundleLinearSolver::kAuto) return options.linear_solver;
  if (num_images <= BundleAdjustmentOptions::kMaxDenseImages) return BundleLinearSolver::kDenseSchur;
  if (num_images <= BundleAdjustmentOptions::kMaxSparseImages &&
      ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    return BundleLinearSolver::kSparseSchur;
  }
  return BundleLinearSolver::kIterativeSchur;
}

// Whether BundleMinimizer::kSchurLm takes the problem (bundle_adjustment.h).
bool UsesSchurLm(const BundleAdjustmentOptions& options, size_t num_images) {
  if (options.minimizer != BundleMinimizer::kSchurLm) return false;
  if (options.linear_solver == BundleLinearSolver::kAuto) {
    return num_images <= BundleAdjustmentOptions::kMaxSchurLmImages;
  }
  return options.linear_solver == BundleLinearSolver::kDenseSchur;
}

ceres::Solver::Options SolverOptions(const BundleAdjustmentOptions& options, BundleLinearSolver solver) {
  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.max_num_iterations = options.max_num_iterations;
  // CostTolerance applies options.function_tolerance (on the buffer, which
  // Ceres then updates every iteration); Ceres's own test would stop on a
  // rounding-level change, so it only catches an exactly unchanged cost.
  solver_options.function_tolerance = 0;
  solver_options.update_state_every_iteration = true;
  solver_options.initial_trust_region_radius = options.initial_trust_region_radius;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  switch (solver) {
    case BundleLinearSolver::kDenseSchur: solver_options.linear_solver_type = ceres::DENSE_SCHUR; break;
    case BundleLinearSolver::kSparseSchur:
      solver_options.linear_solver_type = ceres::SPARSE_SCHUR;
      solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
      break;
    default:
      solver_options.linear_solver_type = ceres::ITERATIVE_SCHUR;
      solver_options.preconditioner_type = options.preconditioner == BundlePreconditioner::kClusterJacobi
                                               ? ceres::CLUSTER_JACOBI
                                               : ceres::SCHUR_JACOBI;
      solver_options.max_linear_solver_iterations = options.max_linear_solver_iterations;
      break;
  }
  // Ceres 2.1 hands work chunks to threads dynamically and reduces per-thread
  // partial sums (cost, gradient) and Schur-complement blocks (under locks)
  // in scheduling order: with 2 threads, ladybug-49-1800's output differs in
  // the 16th digit from run to run. Byte-identical results need one thread.
  solver_options.num_threads = options.deterministic ? 1 : std::max(1, options.num_threads);
  return solver_options;
}

}  // namespace

std::string BundleLossName(BundleLoss loss) {
  switch (loss) {
    case BundleLoss::kTrivial: return "trivial";
    case BundleLoss::kHuber: return "huber";
    case BundleLoss::kCauchy: return "cauchy";
    case BundleLoss::kSoftL1: return "soft_l1";
  }
  return "?";
}

bool BundleLossFromName(const std::string& name, BundleLoss* loss) {
  for (const BundleLoss l : {BundleLoss::kTrivial, BundleLoss::kHuber, BundleLoss::kCauchy, BundleLoss::kSoftL1}) {
    if (BundleLossName(l) == name) {
      *loss = l;
      return true;
    }
  }
  return false;
}

std::string BundleLinearSolverName(BundleLinearSolver solver) {
  switch (solver) {
    case BundleLinearSolver::kAuto: return "auto";
    case BundleLinearSolver::kDenseSchur: return "dense_schur";
    case BundleLinearSolver::kSparseSchur: return "sparse_schur";
    case BundleLinearSolver::kIterativeSchur: return "iterative_schur";
  }
  return "?";
}

bool BundleLinearSolverFromName(const std::string& name, BundleLinearSolver* solver) {
  for (const BundleLinearSolver s : {BundleLinearSolver::kAuto, BundleLinearSolver::kDenseSchur,
                                     BundleLinearSolver::kSparseSchur, BundleLinearSolver::kIterativeSchur}) {
    if (BundleLinearSolverName(s) == name) {
      *solver = s;
      return true;
    }
  }
  return false;
}

std::string BundleMinimizerName(BundleMinimizer minimizer) {
  return minimizer == BundleMinimizer::kSchurLm ? "schur_lm" : "ceres";
}

bool BundleMinimizerFromName(const std::string& name, BundleMinimizer* minimizer) {
  for (const BundleMinimizer m : {BundleMinimizer::kCeres, BundleMinimizer::kSchurLm}) {
    if (BundleMinimizerName(m) == name) {
      *minimizer = m;
      return true;
    }
  }
  return false;
}

void BundleAdjustmentOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("BundleAdjustmentOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (!(loss_scale_px > 0) || !std::isfinite(loss_scale_px)) fail("loss_scale_px must be > 0", loss_scale_px);
  if (num_threads < 0) fail("num_threads must be >= 0", num_threads);
  if (max_num_iterations < 0) fail("max_num_iterations must be >= 0", max_num_iterations);
  if (!(function_tolerance >= 0)) fail("function_tolerance must be >= 0", function_tolerance);
  if (!(gradient_tolerance >= 0)) fail("gradient_tolerance must be >= 0", gradient_tolerance);
  if (!(parameter_tolerance >= 0)) fail("parameter_tolerance must be >= 0", parameter_tolerance);
  if (!(initial_trust_region_radius > 0) || !std::isfinite(initial_trust_region_radius)) {
    fail("initial_trust_region_radius must be > 0", initial_trust_region_radius);
  }
  if (max_linear_solver_iterations < 1) fail("max_linear_solver_iterations must be >= 1", max_linear_solver_iterations);
  if (linear_solver == BundleLinearSolver::kSparseSchur &&
      !ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    throw std::invalid_argument("BundleAdjustmentOptions: sparse_schur needs Ceres built with SuiteSparse");
  }
  if (point2D_weights != nullptr) {
    for (const auto& [image_id, weights] : *point2D_weights) {
      for (const double weight : weights) {
        if (!(weight > 0) || !std::isfinite(weight)) {
          fail("point2D_weights of image " + std::to_string(image_id) + " must be > 0 and finite", weight);
        }
      }
    }
  }
}

double BundleAdjustmentOptions::WeightOf(image_t image_id, point2D_t point2D_idx) const {
  if (point2D_weights == nullptr) return 1.0;
  const auto it = point2D_weights->find(image_id);
  return it == point2D_weights->end() || point2D_idx >= it->second.size() ? 1.0 : it->second[point2D_idx];
}

CameraRefinement BundleAdjustmentOptions::RefinementOf(camera_t camera_id) const {
  const auto it = per_camera.find(camera_id);
  return it == per_camera.end() ? refine_cameras : it->second;
}

std::string ValidateForBundleAdjustment(const Reconstruction& reconstruction) {
  const std::string problem = reconstruction.Validate();
  if (!problem.empty()) return problem;
  for (const auto& [camera_id, camera] : reconstruction.cameras) {
    if (!VisitCameraModel(camera.model_id, [](auto) {})) {
      return "camera " + std::to_string(camera_id) + ": no cost function for model " + camera.ModelName();
    }
  }
  for (const auto& [point3D_id, point3D] : reconstruction.points3D) {
    if (point3D.track.size() < 2) {
      return "point3D " + std::to_string(point3D_id) + " is seen by " + std::to_string(point3D.track.size()) +
             " image(s); bundle adjustment needs at least 2";
    }
  }
  return "";
}

namespace {

// One residual block per observation (ForEachProblemObservation's order).
void AddReprojectionResiduals(const BundleAdjustmentOptions& options, const Reconstruction& reconstruction,
                              const BundleProblem& bundle, ceres::LossFunction* loss, ceres::Problem* problem) {
  ForEachProblemObservation(
      reconstruction, bundle,
      [&](point3D_t, double* xyz, const TrackElement& element, const PoseBlock& pose, const Image& image,
          const Point2D& point2D) {
        ceres::CostFunction* cost = CreateBundleCost(reconstruction.cameras.at(image.camera_id).model_id, point2D.xy,
                                                     options.analytic_jacobians, bundle);
        const double weight = options.WeightOf(element.image_id, element.point2D_idx);
        if (weight != 1) cost = new WeightedCost(cost, weight);
        double* camera = bundle.cameras.at(image.camera_id);
        if (bundle.image_blocks) {
          problem->AddResidualBlock(cost, loss, pose.rotation, xyz);
        } else if (bundle.pose_blocks) {
          problem->AddResidualBlock(cost, loss, pose.rotation, xyz, camera);
        } else {
          problem->AddResidualBlock(cost, loss, pose.rotation, pose.translation, xyz, camera);
        }
      });
}

// Constant blocks, the quaternion manifold, and SubsetManifolds on the camera
// parameters that are not refined.
void SetConstantsAndManifolds(const BundleAdjustmentOptions& options, const Reconstruction& reconstruction,
                              const BundleProblem& bundle, ceres::Problem* problem) {
  for (const auto& [point3D_id, xyz] : bundle.points) {
    if (!options.refine_points || options.fixed_point3D_ids.count(point3D_id) > 0) {
      problem->SetParameterBlockConstant(xyz);
    }
  }
  if (bundle.image_blocks) {
    // A camera here belongs to its image: free with it, constant with it.
    for (const auto& [image_id, block] : bundle.poses) {
      if (block.constant) {
        problem->SetParameterBlockConstant(block.rotation);
        continue;
      }
      const camera_t camera_id = reconstruction.images.at(image_id).camera_id;
      const Camera& camera = reconstruction.cameras.at(camera_id);
      std::vector<int> constant = ConstantCameraParams(camera, options.RefinementOf(camera_id));
      for (int& index : constant) index += 3;  // After the translation.
      problem->SetManifold(block.rotation,
                           new ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::SubsetManifold>(
                               ceres::EigenQuaternionManifold(),
                               ceres::SubsetManifold(3 + static_cast<int>(camera.params.size()), constant)));
    }
    return;
  }
  for (const auto& [image_id, block] : bundle.poses) {
    if (bundle.pose_blocks) {
      if (block.constant) {
        problem->SetParameterBlockConstant(block.rotation);
      } else {
        problem->SetManifold(block.rotation,
                             new ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>(
                                 ceres::EigenQuaternionManifold(), ceres::EuclideanManifold<3>()));
      }
    } else if (block.constant) {
      problem->SetParameterBlockConstant(block.rotation);
      problem->SetParameterBlockConstant(block.translation);
    } else {
      problem->SetManifold(block.rotation, new ceres::EigenQuaternionManifold);
    }
  }
  for (const auto& [camera_id, params] : bundle.cameras) {
    const Camera& camera = reconstruction.cameras.at(camera_id);
    CameraTangent tangent = CameraTangentOf(camera, options.RefinementOf(camera_id));
    const int num_params = static_cast<int>(camera.params.size());
    if (bundle.free_cameras.count(camera_id) == 0 || tangent.free.empty()) {
      problem->SetParameterBlockConstant(params);
    } else if (static_cast<int>(tangent.free.size()) < num_params) {
      problem->SetManifold(params, new CameraParamsManifold(num_params, std::move(tangent)));
    }
  }
}

// Points first in the elimination order (the Schur complement's e-blocks).
std::shared_ptr<ceres::ParameterBlockOrdering> SchurOrdering(const BundleProblem& bundle) {
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (const auto& [point3D_id, xyz] : bundle.points) ordering->AddElementToGroup(xyz, 0);
  for (const auto& [image_id, block] : bundle.poses) {
    ordering->AddElementToGroup(block.rotation, 1);  // The whole block with image or pose blocks.
    if (!bundle.image_blocks && !bundle.pose_blocks) ordering->AddElementToGroup(block.translation, 1);
  }
  if (bundle.image_blocks) return ordering;
  for (const auto& [camera_id, params] : bundle.cameras) ordering->AddElementToGroup(params, 1);
  return ordering;
}

void CopySummary(const ceres::Solver::Summary& summary, BundleAdjustmentReport* report) {
  report->num_parameters = static_cast<size_t>(summary.num_effective_parameters_reduced);
  report->initial_cost = summary.initial_cost;
  report->final_cost = summary.final_cost;
  // Ceres's iterations include the initial evaluation (iteration 0).
  report->num_iterations = std::max(0, static_cast<int>(summary.iterations.size()) - 1);
  report->message = summary.message;
  report->preprocessor_time_s = summary.preprocessor_time_in_seconds;
  report->residual_time_s = summary.residual_evaluation_time_in_seconds;
  report->jacobian_time_s = summary.jacobian_evaluation_time_in_seconds;
  report->linear_solver_time_s = summary.linear_solver_time_in_seconds;
  report->success = summary.IsSolutionUsable() && summary.final_cost <= summary.initial_cost;
  // USER_SUCCESS: CostTolerance stopped it.
  report->converged =
      summary.termination_type == ceres::CONVERGENCE || summary.termination_type == ceres::USER_SUCCESS;
  report->termination = !report->success ? "failure" : report->converged ? "convergence" : "no_convergence";
}

// The index of an image's pose among the problem's (id order).
int PoseIndex(const BundleProblem& bundle, image_t image_id) {
  return static_cast<int>(std::distance(bundle.poses.begin(), bundle.poses.find(image_id)));
}

// The problem for SolveSchurLm: the same blocks and observations
// (ForEachProblemObservation's order), and the same constants (a camera no
// free image uses is constant; otherwise the parameters its refinement frees).
SchurLmProblem SchurLmProblemOf(const BundleAdjustmentOptions& options, const Reconstruction& reconstruction,
                                const BundleProblem& bundle) {
  SchurLmProblem problem;
  std::map<image_t, int> pose_index;
  for (const auto& [image_id, block] : bundle.poses) {
    pose_index[image_id] = static_cast<int>(problem.poses.size());
    problem.poses.push_back(block.rotation);
    problem.pose_constant.push_back(block.constant);
  }
  std::map<camera_t, int> camera_index;
  for (const auto& [camera_id, params] : bundle.cameras) {
    const Camera& camera = reconstruction.cameras.at(camera_id);
    camera_index[camera_id] = static_cast<int>(problem.cameras.size());
    problem.cameras.push_back(params);
    problem.camera_models.push_back(camera.model_id);
    CameraTangent tangent;
    if (bundle.free_cameras.count(camera_id) > 0) tangent = CameraTangentOf(camera, options.RefinementOf(camera_id));
    problem.camera_tangents.push_back(std::move(tangent));
  }
  for (const auto& [point3D_id, xyz] : bundle.points) {
    problem.points.push_back(xyz);
    problem.point_constant.push_back(!options.refine_points || options.fixed_point3D_ids.count(point3D_id) > 0);
  }
  // The observations come in point order: the point's index follows along.
  auto point = bundle.points.begin();
  int point_index = 0;
  ForEachProblemObservation(reconstruction, bundle,
                            [&](point3D_t point3D_id, const double*, const TrackElement& element, const PoseBlock&,
                                const Image& image, const Point2D& point2D) {
                              for (; point->first != point3D_id; ++point) ++point_index;
                              problem.observations.push_back(
                                  {point2D.xy, pose_index.at(element.image_id), point_index,
                                   camera_index.at(image.camera_id),
                                   options.WeightOf(element.image_id, element.point2D_idx)});
                            });
  return problem;
}

// Poses (quaternions renormalized, and copied back into the buffer so that
// the final RMS is that of the written values), cameras, points, and each
// point's error: the mean of the residual norms the solve minimized
// (mirrored behind the camera, so finite where ReprojectionErrorPx is not).
void WriteBack(BundleProblem* bundle, Reconstruction* reconstruction) {
  for (auto& [image_id, block] : bundle->poses) {
    Image& image = reconstruction->images.at(image_id);
    image.cam_from_world.rotation = Eigen::Map<const Eigen::Quaterniond>(block.rotation).normalized();
    image.cam_from_world.translation = Eigen::Map<const Eigen::Vector3d>(block.translation);
    std::copy_n(image.cam_from_world.rotation.coeffs().data(), 4, block.rotation);
  }
  for (const auto& [camera_id, params] : bundle->cameras) {
    std::vector<double>& values = reconstruction->cameras.at(camera_id).params;
    std::copy(params, params + values.size(), values.begin());
  }
  for (const auto& [point3D_id, xyz] : bundle->points) {
    Point3D& point3D = reconstruction->points3D.at(point3D_id);
    point3D.xyz = Eigen::Map<const Eigen::Vector3d>(xyz);
    double sum = 0;
    for (const TrackElement& element : point3D.track) {
      const Image& image = reconstruction->images.at(element.image_id);
      const Camera& camera = reconstruction->cameras.at(image.camera_id);
      double r[2];
      const bool ok = BundleResidual(camera.model_id, camera.params.data(), image.cam_from_world.rotation.coeffs().data(),
                                     image.cam_from_world.translation.data(), xyz,
                                     image.points2D[element.point2D_idx].xy, r);
      sum += ok ? std::hypot(r[0], r[1]) : std::numeric_limits<double>::infinity();
    }
    point3D.error = sum / point3D.track.size();
  }
}

}  // namespace

BundleAdjustmentReport BundleAdjust(const BundleAdjustmentOptions& options, Reconstruction* reconstruction,
                                    const std::function<void(const BundleIteration&)>& callback) {
  const Clock::time_point start = Clock::now();
  options.Check();
  BundleAdjustmentReport report;
  if (options.validate_input) report.message = ValidateForBundleAdjustment(*reconstruction);
  if (!report.message.empty()) {
    report.termination = "invalid_input";
    report.time_s = SecondsSince(start);
    return report;
  }

  BundleProblem bundle;
  SelectBlocks(options, *reconstruction, &bundle);
  const bool schur_lm = UsesSchurLm(options, bundle.poses.size());
  const BundleLinearSolver solver =
      schur_lm ? BundleLinearSolver::kDenseSchur : ChooseLinearSolver(options, bundle.poses.size());
  bundle.image_blocks = !schur_lm && UseImageBlocks(options, *reconstruction, bundle);
  bundle.pose_blocks = schur_lm || (!bundle.image_blocks && options.analytic_jacobians);
  PackBlocks(*reconstruction, &bundle);
  std::unique_ptr<ceres::LossFunction> loss(CreateLoss(options.loss, options.loss_scale_px));
  const Gauge gauge = ChooseGauge(options, *reconstruction, &bundle);
  report.linear_solver = BundleLinearSolverName(solver);
  report.minimizer = BundleMinimizerName(schur_lm ? BundleMinimizer::kSchurLm : BundleMinimizer::kCeres);
  CountObservations(*reconstruction, bundle, &report);
  const std::vector<Observation> observations = ProblemObservations(options, *reconstruction, bundle);
  CostTolerance tolerance(observations, &bundle, loss.get(), options.function_tolerance);
  IterationRecorder recorder(start, &report.iterations, callback, &tolerance);
  const auto report_cost = [&] {
    return options.extended_precision_report ? ProblemCost(observations, loss.get())
                                             : ProblemCost<double>(observations, loss.get());
  };
  const BundleCost initial = report_cost();
  ceres::Solver::Summary summary;
  if (schur_lm) {
    std::unique_ptr<ceres::CostFunction> gauge_cost;
    SchurLmProblem problem = SchurLmProblemOf(options, *reconstruction, bundle);
    if (gauge.second != kInvalidImageId) {
      gauge_cost.reset(PoseBlockGaugeCost(gauge));
      problem.pose_residuals.push_back({gauge_cost.get(), PoseIndex(bundle, gauge.second)});
    }
    problem.loss = loss.get();
    SchurLmOptions lm_options;
    lm_options.max_num_iterations = options.max_num_iterations;
    lm_options.gradient_tolerance = options.gradient_tolerance;
    lm_options.parameter_tolerance = options.parameter_tolerance;
    lm_options.initial_trust_region_radius = options.initial_trust_region_radius;
    lm_options.num_threads = options.num_threads;
    lm_options.callbacks.push_back(&recorder);
    SolveSchurLm(lm_options, &problem, &summary);
  } else {
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    // The blocks are built above, each once (Ceres's checks of every block
    // added took 1% of the mapper's run).
    problem_options.disable_all_safety_checks = true;
    ceres::Problem problem(problem_options);
    AddReprojectionResiduals(options, *reconstruction, bundle, loss.get(), &problem);
    AddGaugeResiduals(gauge, *reconstruction, bundle, &problem);
    SetConstantsAndManifolds(options, *reconstruction, bundle, &problem);
    ceres::Solver::Options solver_options = SolverOptions(options, solver);
    solver_options.linear_solver_ordering = SchurOrdering(bundle);
    solver_options.callbacks.push_back(&recorder);
    ceres::Solve(solver_options, &problem, &summary);
  }
  CopySummary(summary, &report);
  if (summary.termination_type == ceres::USER_SUCCESS) {
    char message[200];
    std::snprintf(message, sizeof(message),
                  "Function tolerance reached. Relative cost decrease (compensated sum): last step %e, "
                  "predicted for the next %e <= %e",
                  tolerance.relative_decrease(), tolerance.next_decrease(), options.function_tolerance);
    report.message = message;
  }
  if (report.success) tolerance.RestoreBest();
  // The costs reported are those of the model's values (the gauge residuals
  // left out), with a compensated sum (extended_precision_report: terms in
  // long double) rather than Ceres's double sums, whose last digits depend
  // on the order of the terms.
  report.initial_cost = initial.cost;
  report.initial_rms_px = initial.rms_px;
  report.final_cost = initial.cost;
  report.final_rms_px = initial.rms_px;
  if (report.success) {
    WriteBack(&bundle, reconstruction);
    const BundleCost final = report_cost();
    report.final_cost = final.cost;
    report.final_rms_px = final.rms_px;
  }
  report.time_s = SecondsSince(start);
  return report;
}

BundleCost EvaluateBundleCost(const Reconstruction& reconstruction, BundleLoss loss, double loss_scale_px) {
  const std::unique_ptr<ceres::LossFunction> loss_function(CreateLoss(loss, loss_scale_px));
  CostSums sums;
  for (const auto& [point3D_id, point3D] : reconstruction.points3D) {
    for (const TrackElement& element : point3D.track) {
      const Image& image = reconstruction.images.at(element.image_id);
      const Camera& camera = reconstruction.cameras.at(image.camera_id);
      AddObservationCost<long double>(camera.model_id, image.points2D[element.point2D_idx].xy,
                         image.cam_from_world.rotation.coeffs().data(), image.cam_from_world.translation.data(),
                         point3D.xyz.data(), camera.params.data(), /*weight=*/1.0, loss_function.get(), &sums);
    }
  }
  return sums.Result();
}

size_t FilterObservations(double max_error_px, Reconstruction* reconstruction, size_t* num_points_removed) {
  size_t removed = 0, points_removed = 0;
  std::vector<point3D_t> to_delete;
  for (auto& [point3D_id, point3D] : reconstruction->points3D) {
    std::vector<TrackElement> kept;
    for (const TrackElement& element : point3D.track) {
      const double error = reconstruction->ReprojectionErrorPx(point3D, element);
      if (std::isfinite(error) && error <= max_error_px) {
        kept.push_back(element);
      } else {
        reconstruction->images.at(element.image_id).points2D[element.point2D_idx].point3D_id = kInvalidPoint3DId;
        ++removed;
      }
    }
    point3D.track = std::move(kept);
    if (point3D.track.size() < 2) to_delete.push_back(point3D_id);
  }
  for (const point3D_t point3D_id : to_delete) {
    removed += reconstruction->points3D.at(point3D_id).track.size();
    reconstruction->DeletePoint3D(point3D_id);
    ++points_removed;
  }
  if (num_points_removed != nullptr) *num_points_removed = points_removed;
  return removed;
}

}  // namespace mvg
