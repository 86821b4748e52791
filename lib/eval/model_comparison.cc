#include "lib/eval/model_comparison.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "lib/geometry/rotation.h"
#include "lib/robust/ransac.h"

namespace mvg {
namespace {

// Angle between two translation directions; 180 when one only is zero (a
// model that puts two cameras at one place has no direction to compare).
double DirectionErrorDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  if ((a.norm() == 0) != (b.norm() == 0)) return 180;
  return AngleBetweenDeg(a, b);
}

// Umeyama's fit of reference centres (Y) to model centres (X), with or
// without scale, for LoRansac.
class CenterAlignmentEstimator {
 public:
  using X_t = Eigen::Vector3d;
  using Y_t = Eigen::Vector3d;
  using M_t = Sim3d;
  static constexpr int kMinNumSamples = 3;

  explicit CenterAlignmentEstimator(bool with_scale = true) : with_scale_(with_scale) {}

  void Estimate(const std::vector<X_t>& X, const std::vector<Y_t>& Y, std::vector<M_t>* models) const {
    models->clear();
    Sim3d reference_from_model;
    if (Fit(X, Y, with_scale_, &reference_from_model)) models->push_back(reference_from_model);
  }

  void Residuals(const std::vector<X_t>& X, const std::vector<Y_t>& Y, const M_t& model,
                 std::vector<double>* residuals) const {
    residuals->resize(X.size());
    for (size_t i = 0; i < X.size(); ++i) (*residuals)[i] = (model * X[i] - Y[i]).squaredNorm();
  }

  // Least-squares fit; false for fewer than 3 points or collinear ones.
  static bool Fit(const std::vector<X_t>& X, const std::vector<Y_t>& Y, bool with_scale, Sim3d* reference_from_model) {
    if (X.size() < 3) return false;
    Eigen::Matrix3Xd src(3, X.size()), dst(3, Y.size());
    for (size_t i = 0; i < X.size(); ++i) {
      src.col(i) = X[i];
      dst.col(i) = Y[i];
    }
    // Collinear (or coincident) centres leave a rotation about their line free.
    const Eigen::Vector3d mean = src.rowwise().mean();
    const Eigen::Matrix3d covariance = (src.colwise() - mean) * (src.colwise() - mean).transpose();
    const Eigen::Vector3d eigenvalues = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues();
    if (!(eigenvalues(1) > 1e-12 * eigenvalues(2))) return false;
    const Eigen::Matrix4d transform = Eigen::umeyama(src, dst, with_scale);
    const Eigen::Matrix3d sR = transform.topLeftCorner<3, 3>();
    const double scale = std::cbrt(sR.determinant());
    if (!(scale > 0) || !std::isfinite(scale)) return false;
    *reference_from_model =
        Sim3d(scale, Eigen::Quaterniond(sR / scale).normalized(), transform.topRightCorner<3, 1>());
    return true;
  }

 private:
  bool with_scale_ = true;
};

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t n = values.size();
  std::nth_element(values.begin(), values.begin() + n / 2, values.end());
  const double upper = values[n / 2];
  if (n % 2) return upper;
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + n / 2));
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0;
  double sum = 0;
  for (const double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

// Aligns per the options; false with the reason.
bool Align(const std::vector<Eigen::Vector3d>& model_centers, const std::vector<Eigen::Vector3d>& reference_centers,
           const ModelComparisonOptions& options, double extent, ModelComparison* out, std::string* error) {
  const size_t n = model_centers.size();
  if (options.alignment == AlignmentMode::kNone) {
    out->reference_from_model = Sim3d();
    out->num_alignment_inliers = n;
    return true;
  }
  const bool with_scale = options.alignment == AlignmentMode::kSim3;
  RansacOptions ransac;
  ransac.max_error = options.max_center_error_relative * extent;
  ransac.min_inlier_ratio = 0;
  ransac.max_num_trials = options.max_ransac_trials;
  ransac.random_seed = options.seed;
  LoRansac<CenterAlignmentEstimator> lo_ransac(ransac, CenterAlignmentEstimator(with_scale),
                                               CenterAlignmentEstimator(with_scale));
  const auto report = lo_ransac.Estimate(model_centers, reference_centers);
  std::vector<Eigen::Vector3d> inlier_model, inlier_reference;
  for (size_t i = 0; i < n; ++i) {
    if (report.success && report.inlier_mask[i]) {
      inlier_model.push_back(model_centers[i]);
      inlier_reference.push_back(reference_centers[i]);
    }
  }
  // The final fit on every inlier (LO already ends there; this keeps the
  // result the least-squares one whatever the last local step was).
  Sim3d reference_from_model;
  if (!report.success || !CenterAlignmentEstimator::Fit(inlier_model, inlier_reference, with_scale,
                                                        &reference_from_model)) {
    *error = std::string("no ") + AlignmentModeName(options.alignment) + " alignment of the " + std::to_string(n) +
             " common camera centres (fewer than 3 agree within " +
             std::to_string(options.max_center_error_relative) + " of the extent, or they are collinear)";
    return false;
  }
  out->reference_from_model = reference_from_model;
  out->num_alignment_inliers = inlier_model.size();
  return true;
}

// The mean of camera centres and the principal axes of their spread
// (eigenvalues ascending, eigenvectors the matching columns of `axes`).
struct CenterSpread {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
};

CenterSpread SpreadOf(const std::vector<Eigen::Vector3d>& centers) {
  CenterSpread spread;
  for (const Eigen::Vector3d& c : centers) spread.mean += c;
  spread.mean /= static_cast<double>(centers.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& c : centers) covariance += (c - spread.mean) * (c - spread.mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  spread.eigenvalues = solver.eigenvalues();
  spread.axes = solver.eigenvectors();
  return spread;
}

// With the reference centres nearly on a line, a centre-based alignment
// leaves the rotation about that line to noise. This takes it from the
// cameras' orientations instead: reference_from_model is rotated about the
// line (through the reference centres' mean, along their main direction) by
// the median over the images of the angle that best aligns each image's
// orientation, theta_i = atan2(tr([a]x C_i), tr C_i - a^T C_i a) with
// C_i = R_0 (R_ref,i^T R_model,i)^T, the maximizer of tr(R_a(theta) C_i).
void RotateAboutCenterLine(const Reconstruction& model, const Reconstruction& reference,
                           const std::map<image_t, image_t>& model_of_reference, const CenterSpread& spread,
                           Sim3d* reference_from_model) {
  const Eigen::Vector3d& mean = spread.mean;
  const Eigen::Vector3d axis = spread.axes.col(2);
  const Eigen::Matrix3d R0 = reference_from_model->rotation.toRotationMatrix();
  std::vector<double> angles;
  for (const auto& [reference_id, model_id] : model_of_reference) {
    // The alignment rotation this image alone asks for: R_ref^T R_model.
    const Eigen::Matrix3d wanted = (reference.images.at(reference_id).cam_from_world.rotation.conjugate() *
                                    model.images.at(model_id).cam_from_world.rotation)
                                       .toRotationMatrix();
    const Eigen::Matrix3d C = R0 * wanted.transpose();
    const double along = axis.dot(C * axis);
    const double sine = (CrossMatrix(axis) * C).trace();
    angles.push_back(std::atan2(sine, C.trace() - along));
  }
  const double angle = Median(angles);
  const Eigen::Quaterniond about_line(Eigen::AngleAxisd(angle, axis));
  reference_from_model->rotation = (about_line * reference_from_model->rotation).normalized();
  reference_from_model->translation = about_line * (reference_from_model->translation - mean) + mean;
}

void ComputeRelativePoseErrors(const Reconstruction& model, const Reconstruction& reference,
                               const std::map<image_t, image_t>& model_of_reference,
                               const ModelComparisonOptions& options, ModelComparison* out) {
  std::vector<double> rotation_errors, translation_errors;
  for (auto i = reference.images.begin(); i != reference.images.end(); ++i) {
    for (auto j = std::next(i); j != reference.images.end(); ++j) {
      const auto mi = model_of_reference.find(i->first), mj = model_of_reference.find(j->first);
      if (mi == model_of_reference.end() || mj == model_of_reference.end()) {
        out->pair_errors_deg.push_back(std::numeric_limits<double>::infinity());
        continue;
      }
      const Rigid3d ref_j_from_i = j->second.cam_from_world * i->second.cam_from_world.Inverse();
      const Rigid3d model_j_from_i =
          model.images.at(mj->second).cam_from_world * model.images.at(mi->second).cam_from_world.Inverse();
      const double rotation_error = RotationErrorDeg(model_j_from_i.rotation, ref_j_from_i.rotation);
      const double translation_error = DirectionErrorDeg(model_j_from_i.translation, ref_j_from_i.translation);
      rotation_errors.push_back(rotation_error);
      translation_errors.push_back(translation_error);
      out->pair_errors_deg.push_back(std::max(rotation_error, translation_error));
    }
  }
  out->num_pairs = out->pair_errors_deg.size();
  out->median_relative_rotation_error_deg = Median(rotation_errors);
  out->median_relative_translation_error_deg = Median(translation_errors);
  out->auc_thresholds_deg = options.auc_thresholds_deg;
  out->auc = PoseAuc(out->pair_errors_deg, options.auc_thresholds_deg);
}

PointAccuracy ComputePointAccuracy(const Reconstruction& model, const RigTruth& truth,
                                   const std::map<image_t, image_t>& reference_of_model,
                                   const Sim3d& reference_from_model, const ModelComparisonOptions& options) {
  PointAccuracy accuracy;
  accuracy.thresholds = options.point_accuracy_thresholds;
  Eigen::AlignedBox3d box;
  for (const auto& [id, point] : truth.model.points3D) box.extend(point.xyz);
  accuracy.extent = box.isEmpty() ? 0 : box.diagonal().norm();
  std::vector<double> errors;
  for (const auto& [id, point] : model.points3D) {
    const Eigen::Vector3d point_in_reference = reference_from_model * point.xyz;
    double best = std::numeric_limits<double>::infinity();
    for (const TrackElement& element : point.track) {
      const auto reference_id = reference_of_model.find(element.image_id);
      if (reference_id == reference_of_model.end()) continue;
      const auto view = truth.views.find(reference_id->second);
      if (view == truth.views.end()) continue;
      const Eigen::Vector3d point_in_cam = view->second.cam_from_world * point_in_reference;
      if (!(point_in_cam.z() > 0)) continue;
      const std::optional<Eigen::Vector2d> xy = view->second.camera.ImgFromCam(point_in_cam);
      if (!xy || !(xy->x() >= 0 && xy->y() >= 0 && xy->x() < view->second.camera.width &&
                   xy->y() < view->second.camera.height)) {
        continue;
      }
      const int col = std::min<int>(view->second.depth.width - 1, static_cast<int>(xy->x()));
      const int row = std::min<int>(view->second.depth.height - 1, static_cast<int>(xy->y()));
      const std::optional<double> interpolated = InterpolateDepth(view->second.depth, *xy);
      const double z = interpolated ? *interpolated : view->second.depth.At(col, row);
      if (!(z > 0)) continue;
      // Distance along the ray from the point to the surface seen there.
      best = std::min(best, std::abs(point_in_cam.z() - z) * point_in_cam.norm() / point_in_cam.z());
    }
    if (std::isfinite(best)) errors.push_back(best);
  }
  accuracy.num_points = errors.size();
  accuracy.median_error = Median(errors);
  for (const double threshold : accuracy.thresholds) {
    const double limit = threshold * accuracy.extent;
    const size_t within = std::count_if(errors.begin(), errors.end(), [&](double e) { return e <= limit; });
    accuracy.fraction_within.push_back(errors.empty() ? 0.0 : static_cast<double>(within) / errors.size());
  }
  return accuracy;
}

}  // namespace

std::optional<AlignmentMode> AlignmentModeFromName(const std::string& name) {
  if (name == "sim3") return AlignmentMode::kSim3;
  if (name == "se3") return AlignmentMode::kSe3;
  if (name == "none") return AlignmentMode::kNone;
  return std::nullopt;
}

const char* AlignmentModeName(AlignmentMode mode) {
  switch (mode) {
    case AlignmentMode::kSim3: return "sim3";
    case AlignmentMode::kSe3: return "se3";
    case AlignmentMode::kNone: return "none";
  }
  return "sim3";
}

void ModelComparisonOptions::Check() const {
  const auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("ModelComparisonOptions: " + what + ", got " + std::to_string(value));
  };
  if (!(max_center_error_relative > 0) || !std::isfinite(max_center_error_relative)) {
    fail("max_center_error_relative must be > 0", max_center_error_relative);
  }
  if (max_ransac_trials < 1) fail("max_ransac_trials must be >= 1", max_ransac_trials);
  for (const double t : auc_thresholds_deg) {
    if (!(t > 0) || !std::isfinite(t)) fail("AUC thresholds must be > 0", t);
  }
  for (const double t : point_accuracy_thresholds) {
    if (!(t > 0) || !std::isfinite(t)) fail("point accuracy thresholds must be > 0", t);
  }
}

std::vector<double> PoseAuc(std::vector<double> errors_deg, const std::vector<double>& thresholds_deg) {
  std::vector<double> aucs;
  std::sort(errors_deg.begin(), errors_deg.end());
  const double n = static_cast<double>(errors_deg.size());
  for (const double threshold : thresholds_deg) {
    if (errors_deg.empty()) {
      aucs.push_back(0);
      continue;
    }
    // Recall steps from (k-1)/n to k/n at errors_deg[k-1]; the curve is the
    // piecewise-linear interpolation through (0, 0) and (e_k, k/n), held at
    // the last recall up to the threshold (trapezoids, as np.trapz there).
    double area = 0, last_error = 0, last_recall = 0;
    for (size_t k = 0; k < errors_deg.size() && errors_deg[k] < threshold; ++k) {
      const double recall = (k + 1) / n;
      area += 0.5 * (recall + last_recall) * (errors_deg[k] - last_error);
      last_error = errors_deg[k];
      last_recall = recall;
    }
    area += last_recall * (threshold - last_error);
    aucs.push_back(area / threshold);
  }
  return aucs;
}

bool CompareModels(const Reconstruction& model, const Reconstruction& reference, const ModelComparisonOptions& options,
                   const RigTruth* truth, ModelComparison* comparison, std::string* error) {
  options.Check();
  if (model.images.empty()) {
    *error = "the model has no images";
    return false;
  }
  if (reference.images.empty()) {
    *error = "the reference has no images";
    return false;
  }
  ModelComparison out;
  out.alignment = options.alignment;
  out.num_model_images = model.images.size();
  out.num_reference_images = reference.images.size();

  std::map<std::string, image_t> model_by_name;
  for (const auto& [id, image] : model.images) model_by_name[image.name] = id;
  std::map<image_t, image_t> model_of_reference, reference_of_model;
  std::vector<Eigen::Vector3d> model_centers, reference_centers;
  for (const auto& [id, image] : reference.images) {
    const auto it = model_by_name.find(image.name);
    if (it == model_by_name.end()) continue;
    model_of_reference[id] = it->second;
    reference_of_model[it->second] = id;
    model_centers.push_back(model.images.at(it->second).CenterInWorld());
    reference_centers.push_back(image.CenterInWorld());
  }
  out.num_common_images = model_centers.size();
  out.registered_fraction = static_cast<double>(out.num_common_images) / out.num_reference_images;
  if (out.num_common_images == 0) {
    *error = "the model and the reference have no image names in common (model e.g. '" +
             model.images.begin()->second.name + "', reference e.g. '" + reference.images.begin()->second.name + "')";
    return false;
  }
  if (options.alignment != AlignmentMode::kNone && out.num_common_images < 3) {
    *error = std::to_string(out.num_common_images) + " common image" + (out.num_common_images == 1 ? "" : "s") +
             ": a " + AlignmentModeName(options.alignment) + " alignment needs at least 3";
    return false;
  }
  for (size_t a = 0; a < reference_centers.size(); ++a) {
    for (size_t b = a + 1; b < reference_centers.size(); ++b) {
      out.extent = std::max(out.extent, (reference_centers[a] - reference_centers[b]).norm());
    }
  }
  if (!(out.extent > 0) && options.alignment != AlignmentMode::kNone) {
    *error = "the reference camera centres of the common images all coincide: no extent to align on";
    return false;
  }
  const CenterSpread spread = SpreadOf(reference_centers);
  out.centers_nearly_collinear =
      !(std::sqrt(std::max(0.0, spread.eigenvalues(1))) > 0.1 * std::sqrt(spread.eigenvalues(2)));
  if (!Align(model_centers, reference_centers, options, out.extent, &out, error)) return false;
  if (out.centers_nearly_collinear && options.alignment != AlignmentMode::kNone) {
    RotateAboutCenterLine(model, reference, model_of_reference, spread, &out.reference_from_model);
  }

  const double inlier_distance = options.max_center_error_relative * out.extent;
  std::vector<double> rotation_errors, center_errors, center_errors_relative;
  size_t k = 0;
  for (const auto& [reference_id, model_id] : model_of_reference) {
    const Image& reference_image = reference.images.at(reference_id);
    const Image& model_image = model.images.at(model_id);
    ImageComparison image;
    image.name = reference_image.name;
    image.reference_image_id = reference_id;
    image.model_image_id = model_id;
    // cam_from_reference = cam_from_model * model_from_reference.
    const Eigen::Quaterniond aligned_rotation =
        model_image.cam_from_world.rotation * out.reference_from_model.rotation.conjugate();
    image.rotation_error_deg = RotationErrorDeg(reference_image.cam_from_world.rotation, aligned_rotation);
    image.center_error = (out.reference_from_model * model_centers[k] - reference_centers[k]).norm();
    image.center_error_relative = out.extent > 0 ? image.center_error / out.extent : 0;
    image.alignment_inlier = options.alignment == AlignmentMode::kNone || image.center_error <= inlier_distance;
    rotation_errors.push_back(image.rotation_error_deg);
    center_errors.push_back(image.center_error);
    center_errors_relative.push_back(image.center_error_relative);
    out.images.push_back(image);
    ++k;
  }
  out.median_rotation_error_deg = Median(rotation_errors);
  out.mean_rotation_error_deg = Mean(rotation_errors);
  out.max_rotation_error_deg = *std::max_element(rotation_errors.begin(), rotation_errors.end());
  out.median_center_error = Median(center_errors);
  out.mean_center_error = Mean(center_errors);
  out.max_center_error = *std::max_element(center_errors.begin(), center_errors.end());
  out.median_center_error_relative = Median(center_errors_relative);

  ComputeRelativePoseErrors(model, reference, model_of_reference, options, &out);

  const ReconstructionStats stats = model.ComputeStats();
  out.num_points3D = stats.num_points3D;
  out.mean_reprojection_error_px = stats.mean_reprojection_error_px;
  out.mean_track_length = stats.mean_track_length;
  if (truth) {
    out.point_accuracy =
        ComputePointAccuracy(model, *truth, reference_of_model, out.reference_from_model, options);
  }
  *comparison = std::move(out);
  return true;
}

}  // namespace mvg
