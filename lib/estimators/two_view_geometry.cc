#include "lib/estimators/two_view_geometry.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <utility>
#include <vector>

#include "lib/geometry/rotation.h"
#include "lib/optim/refine.h"
#include "lib/robust/estimators.h"
#include "lib/robust/ransac.h"
#include "lib/robust/sampler.h"
#include "lib/solvers/essential.h"
#include "lib/solvers/fundamental.h"
#include "lib/solvers/homography.h"
#include "lib/solvers/triangulation.h"

namespace mvg {
namespace {

// x2 = x1 + d, for watermark detection (COLMAP's TranslationTransform).
struct Translation2DEstimator {
  using X_t = Eigen::Vector2d;
  using Y_t = Eigen::Vector2d;
  using M_t = Eigen::Vector2d;
  static constexpr int kMinNumSamples = 1;
  void Estimate(const std::vector<X_t>& X, const std::vector<Y_t>& Y, std::vector<M_t>* models) {
    models->clear();
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < X.size(); ++i) sum += Y[i] - X[i];
    models->push_back(sum / static_cast<double>(X.size()));
  }
  void Residuals(const std::vector<X_t>& X, const std::vector<Y_t>& Y, const M_t& d,
                 std::vector<double>* residuals) {
    residuals->resize(X.size());
    for (size_t i = 0; i < X.size(); ++i) (*residuals)[i] = (Y[i] - X[i] - d).squaredNorm();
  }
};

size_t Count(const std::vector<char>& mask) {
  size_t n = 0;
  for (char m : mask) n += m != 0;
  return n;
}

template <typename T>
std::vector<T> Select(const std::vector<T>& values, const std::vector<char>& mask) {
  std::vector<T> out;
  for (size_t i = 0; i < values.size(); ++i) {
    if (mask[i]) out.push_back(values[i]);
  }
  return out;
}

bool InBorder(const Eigen::Vector2d& xy, const Camera& camera, double border) {
  const double w = static_cast<double>(camera.width), h = static_cast<double>(camera.height);
  return xy.x() < border * w || xy.x() > (1 - border) * w || xy.y() < border * h ||
         xy.y() > (1 - border) * h;
}


// The final least-squares window in noise sigmas: 3.5-4 came closest to the
// gold standard on the rendered courtyard (tests/estimators); 3 cuts true
// matches, 4.5 and more take in matches near an epipolar line by chance.
constexpr double kLeastSquaresWindowSigmas = 4;

// Robust ML-style refinement of cam2_from_cam1 on the Sampson error, in
// normalized units (threshold t):
//  1. Cauchy at t on the RANSAC inliers, so that a model in a wrong basin is
//     pulled by all of them;
//  2. then, three times: take every match within 1.5 t (and, calibrated, in
//     front of both cameras), estimate the noise sigma from the median
//     absolute Sampson residual (1.4826 MAD), and minimize Cauchy at 2 sigma.
//     The wider window takes in the true inliers that noise pushed past t
//     (at sigma = t / 2 about 5% of them), the scale set by the data instead
//     of by t lets the matches near an epipolar line by chance pull little.
//     On synthetic 1 px data this takes the median rotation error from 1.45x
//     to 1.05-1.15x that of least squares on the true inliers (see
//     tests/robust/opencv_compare_test.cc).
//  3. least squares on the matches within 4 sigma, reselected under each new
//     pose until the set stops changing: the maximum-likelihood pose of the
//     matches that agree with it. On the near-planar pairs of a courtyard the
//     pose is weakly fixed by the few points off the dominant plane, and a
//     robust loss leaves it up to 4x farther from least squares on the true
//     matches than this step does (tests/estimators/two_view_accuracy_test).
// Finally the inliers are those within t (and in front, when calibrated).
void RefineTwoViewPose(const std::vector<Eigen::Vector3d>& r1, const std::vector<Eigen::Vector3d>& r2,
                       double threshold, bool calibrated, std::vector<char>* inlier_mask, Rigid3d* cam2_from_cam1) {
  const size_t n = r1.size();
  std::vector<Eigen::Vector2d> n1, n2;
  std::vector<double> residuals, window;
  std::vector<char> in_front;
  // The matches within `max_error` of the epipolar constraint under the
  // current pose (and in front when calibrated), into n1/n2 and `window`.
  const auto select = [&](double max_error, std::vector<char>* mask) {
    SampsonSquaredErrors(r1, r2, EssentialFromRelativePose(*cam2_from_cam1), &residuals);
    if (calibrated) CountPointsInFront(*cam2_from_cam1, r1, r2, &in_front);
    n1.clear();
    n2.clear();
    window.clear();
    for (size_t i = 0; i < n; ++i) {
      const bool keep = residuals[i] <= max_error * max_error && (!calibrated || in_front[i]) && r1[i].z() > 0 &&
                        r2[i].z() > 0;
      if (mask != nullptr) (*mask)[i] = keep;
      if (!keep) continue;
      n1.push_back(r1[i].hnormalized());
      n2.push_back(r2[i].hnormalized());
      window.push_back(std::sqrt(residuals[i]));
    }
  };
  // The noise sigma of the selected matches: 1.4826 x their median absolute
  // Sampson residual (MAD).
  const auto window_sigma = [&] {
    std::nth_element(window.begin(), window.begin() + window.size() / 2, window.end());
    return 1.4826 * window[window.size() / 2];
  };
  // Step 1 on the RANSAC inliers (in front).
  if (calibrated) CountPointsInFront(*cam2_from_cam1, r1, r2, &in_front);
  n1.clear();
  n2.clear();
  for (size_t i = 0; i < n; ++i) {
    if ((*inlier_mask)[i] && (!calibrated || in_front[i]) && r1[i].z() > 0 && r2[i].z() > 0) {
      n1.push_back(r1[i].hnormalized());
      n2.push_back(r2[i].hnormalized());
    }
  }
  RefineOptions refine;
  refine.loss = LossFunctionType::kCauchy;
  refine.loss_scale = threshold;
  RefineRelativePose(refine, n1, n2, cam2_from_cam1);
  // Step 2.
  for (int round = 0; round < 3; ++round) {
    select(1.5 * threshold, nullptr);
    if (window.size() < 5) break;
    const double sigma = window_sigma();
    // Exact data: keep the scale well above rounding.
    refine.loss_scale = std::max(2 * sigma, 1e-3 * threshold);
    if (!RefineRelativePose(refine, n1, n2, cam2_from_cam1)) break;
  }
  // Step 3: least squares (the ML pose under Gaussian noise) on the matches
  // within K sigma, reselected under each new pose until the set stops
  // changing, so that the set agrees with the pose that it gave.
  select(1.5 * threshold, nullptr);
  if (window.size() >= 5) {
    const double sigma = window_sigma();
    const double max_error = std::min(std::max(kLeastSquaresWindowSigmas * sigma, 1e-3 * threshold), threshold);
    RefineOptions least_squares = refine;
    least_squares.loss = LossFunctionType::kTrivial;
    std::vector<char> previous, current(n, 0);
    for (int round = 0; round < 10; ++round) {
      select(max_error, &current);
      if (current == previous || n1.size() < 5) break;
      if (!RefineRelativePose(least_squares, n1, n2, cam2_from_cam1)) break;
      previous = current;
    }
  }
  select(threshold, inlier_mask);
}
}  // namespace

void TwoViewGeometryOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("TwoViewGeometryOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (!(max_error_px > 0) || !std::isfinite(max_error_px)) fail("max_error_px must be > 0", max_error_px);
  if (min_num_inliers < 8) fail("min_num_inliers must be >= 8", min_num_inliers);
  if (!(min_E_F_inlier_ratio >= 0)) fail("min_E_F_inlier_ratio must be >= 0", min_E_F_inlier_ratio);
  if (!(max_H_inlier_ratio >= 0)) fail("max_H_inlier_ratio must be >= 0", max_H_inlier_ratio);
  if (!(max_panoramic_translation >= 0)) fail("max_panoramic_translation must be >= 0", max_panoramic_translation);
  if (!(watermark_border_size >= 0 && watermark_border_size < 0.5))
    fail("watermark_border_size must be in [0, 0.5)", watermark_border_size);
  RansacOptions checked = ransac;
  checked.max_error = max_error_px;
  checked.Check();
}

size_t CountPointsInFront(const Rigid3d& cam2_from_cam1, const std::vector<Eigen::Vector3d>& rays1,
                          const std::vector<Eigen::Vector3d>& rays2, std::vector<char>* in_front) {
  if (in_front != nullptr) in_front->assign(rays1.size(), 0);
  const std::vector<Eigen::Matrix3x4d> cams = {Rigid3d().ToMatrix(), cam2_from_cam1.ToMatrix()};
  std::vector<Eigen::Vector2d> points(2);
  size_t count = 0;
  for (size_t i = 0; i < rays1.size(); ++i) {
    if (!(rays1[i].z() > 0) || !(rays2[i].z() > 0)) continue;
    points[0] = rays1[i].hnormalized();
    points[1] = rays2[i].hnormalized();
    Eigen::Vector3d X;
    if (!TriangulateMidpoint(cams, points, &X) || !HasPositiveDepth(cams, X)) continue;
    ++count;
    if (in_front != nullptr) (*in_front)[i] = 1;
  }
  return count;
}

namespace {

// The matches of one pair as pixels for F and H (undistorted through K when
// the cameras are known, so that lens distortion does not bend epipolar
// lines) and as rays for E.
struct PairPoints {
  std::vector<Eigen::Vector2d> p1, p2;
  std::vector<Eigen::Vector3d> r1, r2;
};

PairPoints GatherPoints(const Camera* camera1, const std::vector<Eigen::Vector2d>& keypoints1,
                        const Camera* camera2, const std::vector<Eigen::Vector2d>& keypoints2,
                        const std::vector<FeatureMatch>& matches) {
  const size_t n = matches.size();
  const bool calibrated = camera1 != nullptr && camera2 != nullptr;
  PairPoints points;
  points.p1.resize(n);
  points.p2.resize(n);
  points.r1.resize(n);
  points.r2.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const FeatureMatch& m = matches[i];
    if (m.point2D_idx1 >= keypoints1.size() || m.point2D_idx2 >= keypoints2.size()) {
      throw std::invalid_argument("EstimateTwoViewGeometry: match (" + std::to_string(m.point2D_idx1) + ", " +
                                  std::to_string(m.point2D_idx2) + ") out of range");
    }
    points.p1[i] = keypoints1[m.point2D_idx1];
    points.p2[i] = keypoints2[m.point2D_idx2];
    if (calibrated) {
      points.r1[i] = camera1->CamFromImg(points.p1[i]);
      points.r2[i] = camera2->CamFromImg(points.p2[i]);
      if (points.r1[i].z() > 0) points.p1[i] = (camera1->CalibrationMatrix() * points.r1[i]).hnormalized();
      if (points.r2[i].z() > 0) points.p2[i] = (camera2->CalibrationMatrix() * points.r2[i]).hnormalized();
    }
  }
  return points;
}

struct ModelReports {
  RansacReport<Eigen::Matrix3d> E, F, H;
  bool ran_F = false;
};

// COLMAP's three robust estimates: E (calibrated, on rays), F and H (on
// pixels). The F and H trials are capped at what E's inliers make worth
// finding.
ModelReports EstimateModels(const TwoViewGeometryOptions& options, bool calibrated, const PairPoints& points,
                            double max_error_normalized, const Camera* camera1, const Camera* camera2,
                            TwoViewStats* stats) {
  const size_t n = points.p1.size();
  RansacOptions ransac = options.ransac;
  ransac.max_error = options.max_error_px;
  ModelReports reports;
  const bool run_E = calibrated && options.method != TwoViewMethod::kSevenPoint;
  reports.ran_F = !calibrated || options.method == TwoViewMethod::kSevenPoint || options.method == TwoViewMethod::kAuto;
  // A model matters only with at least a number of inliers known before
  // its RANSAC: min_num_inliers for any model (fewer give no geometry), F
  // (auto) at least E's, H (planar/panoramic) more than max_H_inlier_ratio
  // of E's (or F's) once those give a geometry. The stopping rule at that
  // inlier ratio caps the trials with the same confidence, instead of
  // running to max_num_trials when (as usual for H, and for all three on
  // a pair of unrelated views) the model does not exist: on the 30 views
  // of docs/match.md, the 60 pairs that verify nothing ran 30000 trials
  // each.
  const size_t min_inliers = static_cast<size_t>(options.min_num_inliers);
  const auto cap_trials = [&](RansacOptions* o, size_t min_inliers_that_matter, size_t sample_size) {
    if (min_inliers_that_matter == 0) return;
    o->max_num_trials = static_cast<int>(std::max<size_t>(
        static_cast<size_t>(o->min_num_trials),
        RansacNumTrials(min_inliers_that_matter, n, sample_size, o->confidence, 1,
                        static_cast<size_t>(o->max_num_trials))));
  };
  if (run_E) {
    RansacOptions e_options = ransac;
    e_options.max_error = max_error_normalized;
    e_options.random_seed = options.ransac.random_seed;
    cap_trials(&e_options, min_inliers, options.method == TwoViewMethod::kEightPoint ? 8 : 5);
    if (options.method == TwoViewMethod::kEightPoint) {
      reports.E = LoRansac<EssentialMatrix8PointEstimator>(e_options).Estimate(points.r1, points.r2);
    } else {
      reports.E = LoRansac<EssentialMatrix5PointEstimator, EssentialMatrix8PointEstimator>(e_options)
                      .Estimate(points.r1, points.r2);
    }
    stats->num_trials += reports.E.num_trials;
  }
  const size_t num_E_ransac = reports.E.success ? reports.E.support.num_inliers : 0;
  if (reports.ran_F) {
    RansacOptions f_options = ransac;
    f_options.random_seed = MixSeed(options.ransac.random_seed, 1);
    cap_trials(&f_options, options.method == TwoViewMethod::kAuto ? std::max(num_E_ransac, min_inliers) : min_inliers,
               7);
    reports.F = LoRansac<FundamentalMatrix7PointEstimator, FundamentalMatrix8PointEstimator>(f_options)
                    .Estimate(points.p1, points.p2);
    stats->num_trials += reports.F.num_trials;
  }
  {
    RansacOptions h_options = ransac;
    h_options.random_seed = MixSeed(options.ransac.random_seed, 2);
    const size_t num_EF = num_E_ransac > 0 ? num_E_ransac : (reports.F.success ? reports.F.support.num_inliers : 0);
    cap_trials(&h_options,
               num_EF >= min_inliers ? static_cast<size_t>(options.max_H_inlier_ratio * static_cast<double>(num_EF))
                                     : min_inliers,
               4);
    reports.H = LoRansac<HomographyEstimator>(h_options).Estimate(points.p1, points.p2);
    stats->num_trials += reports.H.num_trials;
  }
  // 7-point with cameras: E from F, on the F inliers.
  if (calibrated && options.method == TwoViewMethod::kSevenPoint && reports.F.success) {
    reports.E = reports.F;
    reports.E.model = ProjectToEssential(camera2->CalibrationMatrix().transpose() * reports.F.model *
                                         camera1->CalibrationMatrix());
  }
  stats->num_E_inliers = reports.E.success ? reports.E.support.num_inliers : 0;
  stats->num_F_inliers = reports.ran_F && reports.F.success ? reports.F.support.num_inliers : 0;
  stats->num_H_inliers = reports.H.success ? reports.H.support.num_inliers : 0;
  return reports;
}

// COLMAP's classification by inlier counts: E explains F's inliers
// (calibrated), else F (uncalibrated), else H alone; planar or panoramic when
// H explains most of them. Returns the inlier mask of the model chosen, or
// null (degenerate).
const std::vector<char>* Classify(const TwoViewGeometryOptions& options, bool calibrated, const ModelReports& reports,
                                  TwoViewConfig* config) {
  const size_t num_E = reports.E.success ? reports.E.support.num_inliers : 0;
  const size_t num_F = reports.F.success ? reports.F.support.num_inliers : (reports.ran_F ? 0 : num_E);
  const size_t num_H = reports.H.success ? reports.H.support.num_inliers : 0;
  const size_t min_inliers = static_cast<size_t>(options.min_num_inliers);
  const auto planar_or = [&](size_t num, TwoViewConfig otherwise) {
    return static_cast<double>(num_H) / static_cast<double>(num) > options.max_H_inlier_ratio
               ? TwoViewConfig::kPlanarOrPanoramic
               : otherwise;
  };
  if (calibrated && num_E >= min_inliers &&
      (num_F == 0 || static_cast<double>(num_E) / static_cast<double>(num_F) >= options.min_E_F_inlier_ratio)) {
    *config = planar_or(num_E, TwoViewConfig::kCalibrated);
    return &reports.E.inlier_mask;
  }
  if (reports.ran_F && num_F >= min_inliers) {
    *config = planar_or(num_F, TwoViewConfig::kUncalibrated);
    return &reports.F.inlier_mask;
  }
  if (num_H >= min_inliers) {
    *config = TwoViewConfig::kPlanarOrPanoramic;
    return &reports.H.inlier_mask;
  }
  return nullptr;
}

// COLMAP's watermark test: most inliers near the border of both images and
// explained by one image-space translation.
bool IsWatermark(const TwoViewGeometryOptions& options, const Camera& camera1,
                 const std::vector<Eigen::Vector2d>& keypoints1, const Camera& camera2,
                 const std::vector<Eigen::Vector2d>& keypoints2, const std::vector<FeatureMatch>& matches,
                 const std::vector<char>& inlier_mask) {
  std::vector<Eigen::Vector2d> b1, b2;
  for (size_t i = 0; i < matches.size(); ++i) {
    if (!inlier_mask[i]) continue;
    const Eigen::Vector2d& k1 = keypoints1[matches[i].point2D_idx1];
    const Eigen::Vector2d& k2 = keypoints2[matches[i].point2D_idx2];
    if (InBorder(k1, camera1, options.watermark_border_size) && InBorder(k2, camera2, options.watermark_border_size)) {
      b1.push_back(k1);
      b2.push_back(k2);
    }
  }
  const double min_inliers = options.watermark_min_inlier_ratio * static_cast<double>(Count(inlier_mask));
  if (b1.empty() || static_cast<double>(b1.size()) < min_inliers) return false;
  RansacOptions w_options = options.ransac;
  w_options.max_error = options.max_error_px;
  w_options.min_inlier_ratio = 0;
  w_options.random_seed = MixSeed(options.ransac.random_seed, 3);
  const auto report = LoRansac<Translation2DEstimator>(w_options).Estimate(b1, b2);
  return report.success && static_cast<double>(report.support.num_inliers) >= min_inliers;
}

// The pose from the calibrated homography's decomposition (R, t/d): a
// candidate without translation means rotation only (panoramic); otherwise
// the candidate with most inliers in front, t normalized (planar). Nothing
// if no candidate has any.
struct HomographyPose {
  Rigid3d cam2_from_cam1;
  bool panoramic = false;
};
std::optional<HomographyPose> PoseFromHomography(const TwoViewGeometryOptions& options, const Eigen::Matrix3d& H,
                                                 const Camera& camera1, const Camera& camera2,
                                                 const std::vector<Eigen::Vector3d>& in1,
                                                 const std::vector<Eigen::Vector3d>& in2) {
  const Eigen::Matrix3d Hn = camera2.CalibrationMatrix().inverse() * H * camera1.CalibrationMatrix();
  std::vector<Rigid3d> poses;
  std::vector<Eigen::Vector3d> normals;
  DecomposeHomography(Hn, &poses, &normals);
  size_t best_in_front = 0;
  std::optional<HomographyPose> best;
  for (const Rigid3d& pose : poses) {
    if (pose.translation.norm() <= options.max_panoramic_translation) {
      return HomographyPose{Rigid3d(pose.rotation, Eigen::Vector3d::Zero()), true};
    }
    const size_t in_front = CountPointsInFront(pose, in1, in2);
    if (in_front > best_in_front) {
      best_in_front = in_front;
      best = HomographyPose{Rigid3d(pose.rotation, pose.translation.normalized()), false};
    }
  }
  return best;
}

// MSAC score of a pose over all matches on the Sampson error, those behind a
// camera counted as outliers (the Sampson error alone cannot tell E's
// twisted pair apart). Lower is better.
double PoseScore(const Rigid3d& cam2_from_cam1, const PairPoints& points, double max_error) {
  std::vector<double> residuals;
  std::vector<char> in_front;
  SampsonSquaredErrors(points.r1, points.r2, EssentialFromRelativePose(cam2_from_cam1), &residuals);
  CountPointsInFront(cam2_from_cam1, points.r1, points.r2, &in_front);
  const double e2 = max_error * max_error;
  double sum = 0;
  for (size_t i = 0; i < residuals.size(); ++i) sum += in_front[i] ? std::min(residuals[i], e2) : e2;
  return sum;
}

// cam2_from_cam1 of a calibrated pair (not a watermark): from H for planar or
// panoramic pairs (or from E when E explains the matches better: a courtyard
// whose floor dominates but whose walls fix the pose), else from E (or from
// F through the cameras); then refined on the Sampson error (not for a
// panoramic pair, which has no epipolar geometry), the inliers re-selected
// and restricted to those in front. Updates config, E, F, the pose,
// num_in_front and inlier_mask.
void EstimateRelativePose(const TwoViewGeometryOptions& options, const Camera& camera1, const Camera& camera2,
                          const PairPoints& points, const ModelReports& reports, double max_error_normalized,
                          TwoViewGeometry* geometry, std::vector<char>* inlier_mask) {
  const size_t n = points.r1.size();
  const std::vector<Eigen::Vector3d> in1 = Select(points.r1, *inlier_mask), in2 = Select(points.r2, *inlier_mask);
  // Replaces the pose by `candidate` when it scores better.
  const auto keep_better = [&](const Rigid3d& candidate) {
    if (PoseScore(candidate, points, max_error_normalized) <
        PoseScore(geometry->cam2_from_cam1, points, max_error_normalized)) {
      geometry->cam2_from_cam1 = candidate;
    }
  };
  bool have_pose = false;
  if (geometry->config == TwoViewConfig::kPlanarOrPanoramic && reports.H.success) {
    if (const auto from_H = PoseFromHomography(options, reports.H.model, camera1, camera2, in1, in2)) {
      geometry->cam2_from_cam1 = from_H->cam2_from_cam1;
      geometry->config = from_H->panoramic ? TwoViewConfig::kPanoramic : TwoViewConfig::kPlanar;
      have_pose = true;
    }
  }
  if (have_pose && geometry->config == TwoViewConfig::kPlanar && reports.E.success) {
    Rigid3d pose;
    if (RelativePoseFromEssential(reports.E.model, in1, in2, &pose, nullptr) > 0) keep_better(pose);
  }
  if (!have_pose && geometry->config != TwoViewConfig::kPanoramic && (reports.E.success || reports.F.success)) {
    const Eigen::Matrix3d E = reports.E.success ? reports.E.model
                                                : ProjectToEssential(camera2.CalibrationMatrix().transpose() *
                                                                     reports.F.model * camera1.CalibrationMatrix());
    Rigid3d pose;
    if (RelativePoseFromEssential(E, in1, in2, &pose, nullptr) > 0) {
      geometry->cam2_from_cam1 = pose;
      have_pose = true;
    }
    // A scene dominated by one plane (H explains most E inliers, though not
    // enough for PLANAR) gives E the plane's two-fold ambiguity: RANSAC can
    // return the wrong member, whose best decomposition has a large share
    // of the points behind a camera (a courtyard pair seen from opposite
    // sides: 211 of 390 in front, 120 degrees off). The homography's
    // candidates compete on the same MSAC-with-cheirality score.
    if (have_pose && reports.H.success && geometry->config != TwoViewConfig::kUncalibrated) {
      const auto from_H = PoseFromHomography(options, reports.H.model, camera1, camera2, in1, in2);
      if (from_H && !from_H->panoramic) keep_better(from_H->cam2_from_cam1);
    }
  }
  if (have_pose && options.refine && geometry->config != TwoViewConfig::kPanoramic) {
    // Uncalibrated pairs (E does not explain F's inliers) keep F's inliers.
    const bool is_calibrated = geometry->config != TwoViewConfig::kUncalibrated;
    std::vector<char> e_mask = *inlier_mask;
    RefineTwoViewPose(points.r1, points.r2, max_error_normalized, is_calibrated, &e_mask, &geometry->cam2_from_cam1);
    if (is_calibrated) *inlier_mask = e_mask;
    geometry->E = EssentialFromRelativePose(geometry->cam2_from_cam1);
    geometry->E /= geometry->E.norm() / std::sqrt(2.0);
    geometry->F = FundamentalFromEssential(geometry->E, camera1.CalibrationMatrix(), camera2.CalibrationMatrix());
  }
  if (have_pose && geometry->config != TwoViewConfig::kPanoramic) {
    std::vector<char> in_front;
    CountPointsInFront(geometry->cam2_from_cam1, points.r1, points.r2, &in_front);
    // Calibrated inliers must also be in front of both cameras.
    if (geometry->config == TwoViewConfig::kCalibrated) {
      for (size_t i = 0; i < n; ++i) (*inlier_mask)[i] = (*inlier_mask)[i] && in_front[i];
    }
    size_t count = 0;
    for (size_t i = 0; i < n; ++i) count += (*inlier_mask)[i] && in_front[i];
    geometry->num_in_front = static_cast<uint32_t>(count);
  }
  if (geometry->config == TwoViewConfig::kPlanarOrPanoramic && have_pose) geometry->config = TwoViewConfig::kPlanar;
}

// A point is on the dominant image line when within the larger of the
// inlier threshold and this fraction of the points' spread along it.
constexpr double kCollinearBandRatio = 0.02;
// Inliers with fewer than this fraction of them off that line are collinear.
constexpr double kMinOffLineFraction = 0.1;

// The line through `points` (least squares: their mean and principal
// direction), as the unit normal, the offset along it and the standard
// deviation of the points along the line.
struct ImageLine {
  Eigen::Vector2d normal = Eigen::Vector2d::UnitY();
  double offset = 0, spread = 0;
  double Distance(const Eigen::Vector2d& xy) const { return std::abs(normal.dot(xy) - offset); }
};
ImageLine FitImageLine(const std::vector<Eigen::Vector2d>& points) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& xy : points) mean += xy;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2d& xy : points) covariance += (xy - mean) * (xy - mean).transpose();
  covariance /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(covariance);
  ImageLine line;
  line.normal = eigen.eigenvectors().col(0);  // the smaller eigenvalue's
  line.offset = line.normal.dot(mean);
  line.spread = std::sqrt(std::max(eigen.eigenvalues()(1), 0.0));
  return line;
}

// True when the masked keypoints (of the first or second image of each
// match) lie on one image line but for a few: their 3D points are on a line,
// or on a plane through both centres, and a whole family of E, F and H fits
// them, so the pose found is arbitrary (#16: points on a 3D line gave
// CALIBRATED pairs 179 degrees off, and mvg-sfm a model from them). The few
// off the line are outliers that the family member RANSAC chose happens to
// explain, so the line is fitted to the half of the points nearest to a
// first fit (a spread measured over all of them would count those outliers
// as width: with one build's rounding, a line of points gave a pair 179
// degrees off again).
bool NearlyCollinear(const std::vector<Eigen::Vector2d>& keypoints, const std::vector<FeatureMatch>& matches,
                     const std::vector<char>& mask, bool first, double max_error_px) {
  std::vector<Eigen::Vector2d> points;
  for (size_t i = 0; i < matches.size(); ++i) {
    if (mask[i]) points.push_back(keypoints[first ? matches[i].point2D_idx1 : matches[i].point2D_idx2]);
  }
  if (points.size() < 3) return true;
  const ImageLine rough = FitImageLine(points);
  std::vector<std::pair<double, size_t>> by_distance;
  for (size_t i = 0; i < points.size(); ++i) by_distance.push_back({rough.Distance(points[i]), i});
  std::sort(by_distance.begin(), by_distance.end());
  std::vector<Eigen::Vector2d> nearest;
  for (size_t i = 0; i < (points.size() + 1) / 2; ++i) nearest.push_back(points[by_distance[i].second]);
  const ImageLine line = FitImageLine(nearest);
  const double band = std::max(max_error_px, kCollinearBandRatio * line.spread);
  size_t off = 0;
  for (const Eigen::Vector2d& xy : points) off += line.Distance(xy) > band;
  return static_cast<double>(off) < kMinOffLineFraction * static_cast<double>(points.size());
}

// One geometry from the matches: points, the three robust models, the
// configuration, the watermark test, the relative pose, the inliers.
TwoViewGeometry EstimateSingleTwoViewGeometry(const TwoViewGeometryOptions& options,
                                              const Camera* camera1, const std::vector<Eigen::Vector2d>& keypoints1,
                                              const Camera* camera2, const std::vector<Eigen::Vector2d>& keypoints2,
                                              const std::vector<FeatureMatch>& matches, TwoViewStats* stats) {
  const bool calibrated = camera1 != nullptr && camera2 != nullptr;
  if (!calibrated && (options.method == TwoViewMethod::kFivePoint || options.method == TwoViewMethod::kEightPoint)) {
    throw std::invalid_argument("EstimateTwoViewGeometry: the 5-point and 8-point E methods need both cameras");
  }
  TwoViewStats local_stats;
  TwoViewStats& st = stats != nullptr ? *stats : local_stats;
  st = TwoViewStats();
  st.num_matches = matches.size();
  TwoViewGeometry geometry;
  geometry.config = TwoViewConfig::kDegenerate;
  if (matches.size() < static_cast<size_t>(options.min_num_inliers)) return geometry;

  const PairPoints points = GatherPoints(camera1, keypoints1, camera2, keypoints2, matches);
  const double max_error_normalized =
      calibrated ? 0.5 * (camera1->ImgToNormalizedThreshold(options.max_error_px) +
                          camera2->ImgToNormalizedThreshold(options.max_error_px))
                 : 0;
  const ModelReports reports = EstimateModels(options, calibrated, points, max_error_normalized, camera1, camera2, &st);
  const std::vector<char>* mask = Classify(options, calibrated, reports, &geometry.config);
  if (mask == nullptr) return geometry;  // Degenerate.
  if (NearlyCollinear(keypoints1, matches, *mask, true, options.max_error_px) ||
      NearlyCollinear(keypoints2, matches, *mask, false, options.max_error_px)) {
    geometry.config = TwoViewConfig::kDegenerate;
    return geometry;
  }
  if (reports.E.success) geometry.E = reports.E.model;
  if (reports.F.success) geometry.F = reports.F.model;
  if (reports.H.success) geometry.H = reports.H.model;
  if (calibrated && !reports.F.success && reports.E.success) {
    geometry.F = FundamentalFromEssential(geometry.E, camera1->CalibrationMatrix(), camera2->CalibrationMatrix());
  }

  std::vector<char> inlier_mask = *mask;
  if (options.detect_watermark && calibrated &&
      IsWatermark(options, *camera1, keypoints1, *camera2, keypoints2, matches, inlier_mask)) {
    geometry.config = TwoViewConfig::kWatermark;
  }
  if (calibrated && geometry.config != TwoViewConfig::kWatermark) {
    EstimateRelativePose(options, *camera1, *camera2, points, reports, max_error_normalized, &geometry, &inlier_mask);
  }
  for (size_t i = 0; i < matches.size(); ++i) {
    if (inlier_mask[i]) geometry.inlier_matches.push_back(matches[i]);
  }
  if (geometry.inlier_matches.size() < static_cast<size_t>(options.min_num_inliers)) {
    geometry.config = TwoViewConfig::kDegenerate;
    geometry.inlier_matches.clear();
    geometry.num_in_front = 0;
  }
  return geometry;
}

}  // namespace

TwoViewGeometry EstimateTwoViewGeometry(const TwoViewGeometryOptions& options,
                                        const Camera* camera1, const std::vector<Eigen::Vector2d>& keypoints1,
                                        const Camera* camera2, const std::vector<Eigen::Vector2d>& keypoints2,
                                        const std::vector<FeatureMatch>& matches, TwoViewStats* stats) {
  options.Check();
  if (!options.multiple_models) {
    return EstimateSingleTwoViewGeometry(options, camera1, keypoints1, camera2, keypoints2, matches, stats);
  }
  // COLMAP's EstimateMultipleTwoViewGeometries: estimate, remove the
  // inliers, repeat on the rest until nothing is found.
  TwoViewStats total;
  total.num_matches = matches.size();
  std::vector<TwoViewGeometry> found;
  std::vector<FeatureMatch> remaining = matches;
  TwoViewGeometryOptions round_options = options;
  for (int round = 0; remaining.size() >= static_cast<size_t>(options.min_num_inliers); ++round) {
    round_options.ransac.random_seed = MixSeed(options.ransac.random_seed, 100 + static_cast<uint64_t>(round));
    TwoViewStats st;
    TwoViewGeometry g =
        EstimateSingleTwoViewGeometry(round_options, camera1, keypoints1, camera2, keypoints2, remaining, &st);
    total.num_trials += st.num_trials;
    if (round == 0) {
      total.num_E_inliers = st.num_E_inliers;
      total.num_F_inliers = st.num_F_inliers;
      total.num_H_inliers = st.num_H_inliers;
    }
    if (g.config == TwoViewConfig::kDegenerate) break;
    std::vector<char> inlier(remaining.size(), 0);
    {
      // inlier_matches keep the order of `remaining`.
      size_t j = 0;
      for (size_t i = 0; i < remaining.size() && j < g.inlier_matches.size(); ++i) {
        if (remaining[i].point2D_idx1 == g.inlier_matches[j].point2D_idx1 &&
            remaining[i].point2D_idx2 == g.inlier_matches[j].point2D_idx2) {
          inlier[i] = 1;
          ++j;
        }
      }
    }
    std::vector<FeatureMatch> rest;
    for (size_t i = 0; i < remaining.size(); ++i) {
      if (!inlier[i]) rest.push_back(remaining[i]);
    }
    remaining = std::move(rest);
    if (g.config == TwoViewConfig::kWatermark && options.multiple_ignore_watermark) continue;
    found.push_back(std::move(g));
  }
  if (stats != nullptr) *stats = total;
  if (found.empty()) {
    TwoViewGeometry none;
    none.config = TwoViewConfig::kDegenerate;
    return none;
  }
  if (found.size() == 1) return found.front();
  // MULTIPLE: the first (largest) model's matrices and pose, every model's
  // inliers.
  TwoViewGeometry multiple = found.front();
  multiple.config = TwoViewConfig::kMultiple;
  multiple.num_in_front = 0;
  for (size_t k = 1; k < found.size(); ++k) {
    multiple.inlier_matches.insert(multiple.inlier_matches.end(), found[k].inlier_matches.begin(),
                                   found[k].inlier_matches.end());
  }
  for (const TwoViewGeometry& g : found) multiple.num_in_front += g.num_in_front;
  return multiple;
}

}  // namespace mvg
