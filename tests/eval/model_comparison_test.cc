#include "lib/eval/model_comparison.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "lib/io/colmap_model.h"
#include "tests/eval/rendered_scene.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

constexpr double kZeroDeg = 1e-8;
constexpr double kZeroRelative = 1e-10;

// Maps every pose and point of `reconstruction` by b_from_a.
Reconstruction Transformed(const Reconstruction& reconstruction, const Sim3d& b_from_a) {
  Reconstruction out = reconstruction;
  for (auto& [id, image] : out.images) image.cam_from_world = b_from_a.TransformCamFromWorld(image.cam_from_world);
  for (auto& [id, point] : out.points3D) point.xyz = b_from_a * point.xyz;
  return out;
}

Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  Eigen::Vector3d v;
  do {
    v = test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1});
  } while (v.norm() < 0.1 || v.norm() > 1);
  return v.normalized();
}

// Rotates image `image`'s camera by angle_deg about a random axis (about its
// centre) and moves its centre by `shift` in a random direction.
void Perturb(std::mt19937_64& rng, double angle_deg, double shift, Image* image) {
  const Eigen::Vector3d center = image->CenterInWorld() + shift * RandomUnit(rng);
  const Eigen::Quaterniond rotation =
      (Eigen::Quaterniond(Eigen::AngleAxisd(angle_deg * M_PI / 180, RandomUnit(rng))) * image->cam_from_world.rotation)
          .normalized();
  image->cam_from_world = Rigid3d(rotation, -(rotation * center));
}

ModelComparison Compare(const Reconstruction& model, const Reconstruction& reference, AlignmentMode mode,
                        const RigTruth* truth = nullptr) {
  ModelComparisonOptions options;
  options.alignment = mode;
  ModelComparison comparison;
  std::string error;
  EXPECT_TRUE(CompareModels(model, reference, options, truth, &comparison, &error)) << error;
  return comparison;
}

TEST(ModelComparison, KnownSimilarityGivesZeroError) {
  std::mt19937_64 rng = test::TestRng();
  const Reconstruction reference = test::RandomReconstruction(rng, 12, 100);
  const Sim3d model_from_reference(3.7, test::RandomRotation(rng), Eigen::Vector3d(4, -2, 9));
  for (const AlignmentMode mode : {AlignmentMode::kSim3, AlignmentMode::kSe3}) {
    const Sim3d applied = mode == AlignmentMode::kSim3
                              ? model_from_reference
                              : Sim3d(1, model_from_reference.rotation, model_from_reference.translation);
    const ModelComparison c = Compare(Transformed(reference, applied), reference, mode);
    EXPECT_EQ(c.num_common_images, 12u);
    EXPECT_EQ(c.num_alignment_inliers, 12u);
    EXPECT_DOUBLE_EQ(c.registered_fraction, 1.0);
    EXPECT_LT(c.max_rotation_error_deg, kZeroDeg);
    EXPECT_LT(c.max_center_error, kZeroRelative * c.extent);
    EXPECT_NEAR(c.reference_from_model.scale * applied.scale, 1.0, 1e-12);
    EXPECT_EQ(c.num_pairs, 66u);
    for (const double auc : c.auc) EXPECT_NEAR(auc, 1.0, 1e-9);
    EXPECT_LT(c.median_relative_rotation_error_deg, kZeroDeg);
    EXPECT_LT(c.median_relative_translation_error_deg, kZeroDeg);
    EXPECT_EQ(c.num_points3D, reference.points3D.size());
    EXPECT_FALSE(c.centers_nearly_collinear);
  }
  // Without alignment the same model is off by the transform.
  const ModelComparison none = Compare(Transformed(reference, model_from_reference), reference, AlignmentMode::kNone);
  EXPECT_GT(none.median_center_error, 1.0);
  // Relative poses do not depend on the alignment: still exact (up to scale).
  for (const double auc : none.auc) EXPECT_NEAR(auc, 1.0, 1e-9);
}

// Noise of known size per image comes back exactly without alignment, and
// closely through a similarity fit on many images.
TEST(ModelComparison, KnownRotationAndCenterNoiseIsReported) {
  std::mt19937_64 rng = test::TestRng();
  const Reconstruction reference = test::RandomReconstruction(rng, 60, 50);
  Reconstruction model = reference;
  std::map<image_t, std::pair<double, double>> noise;
  for (auto& [id, image] : model.images) {
    const double angle_deg = test::Uniform(rng, 0.1, 2.0), shift = test::Uniform(rng, 0.01, 0.1);
    Perturb(rng, angle_deg, shift, &image);
    noise[id] = {angle_deg, shift};
  }
  const ModelComparison none = Compare(model, reference, AlignmentMode::kNone);
  for (const ImageComparison& image : none.images) {
    EXPECT_NEAR(image.rotation_error_deg, noise.at(image.reference_image_id).first, 1e-9) << image.name;
    EXPECT_NEAR(image.center_error, noise.at(image.reference_image_id).second, 1e-9) << image.name;
    EXPECT_NEAR(image.center_error_relative, image.center_error / none.extent, 1e-15);
  }
  const Sim3d model_from_reference(0.25, test::RandomRotation(rng), Eigen::Vector3d(-1, 2, 0.5));
  const ModelComparison sim3 = Compare(Transformed(model, model_from_reference), reference, AlignmentMode::kSim3);
  // The fit absorbs a little of the noise: the mean centre shift over 60
  // images moves the alignment by about 0.06 / sqrt(60), the rotation by that
  // over the 8 m radius (about 0.05 deg).
  for (const ImageComparison& image : sim3.images) {
    EXPECT_NEAR(image.rotation_error_deg, noise.at(image.reference_image_id).first, 0.1) << image.name;
    EXPECT_NEAR(image.center_error, noise.at(image.reference_image_id).second, 0.03) << image.name;
  }
  EXPECT_NEAR(sim3.median_rotation_error_deg, none.median_rotation_error_deg, 0.05);
}

TEST(ModelComparison, RobustAlignmentIgnoresGrossOutliers) {
  std::mt19937_64 rng = test::TestRng();
  const Reconstruction reference = test::RandomReconstruction(rng, 20, 50);
  Reconstruction model = reference;
  int k = 0;
  for (auto& [id, image] : model.images) {
    if (k++ % 5 == 0) Perturb(rng, 30, 5, &image);  // 4 of 20 images far off.
  }
  const ModelComparison c = Compare(Transformed(model, Sim3d(2, test::RandomRotation(rng), Eigen::Vector3d(1, 1, 1))),
                                    reference, AlignmentMode::kSim3);
  EXPECT_EQ(c.num_alignment_inliers, 16u);
  k = 0;
  for (const ImageComparison& image : c.images) {
    if (k++ % 5 == 0) {
      EXPECT_FALSE(image.alignment_inlier);
      EXPECT_NEAR(image.center_error, 5, 1e-6);
    } else {
      EXPECT_TRUE(image.alignment_inlier);
      EXPECT_LT(image.rotation_error_deg, kZeroDeg);
      EXPECT_LT(image.center_error, 1e-9);
    }
  }
}

// Ten cameras 1 apart along x, within 0.05 of the line: nearly collinear.
Reconstruction NarrowWalk(std::mt19937_64& rng) {
  Reconstruction walk = test::RandomReconstruction(rng, 10, 20);
  int k = 0;
  for (auto& [id, image] : walk.images) {
    const Eigen::Vector2d yz = test::UniformVector2(rng, {-0.05, -0.05}, {0.05, 0.05});
    const Eigen::Vector3d center(k++, yz.x(), yz.y());
    image.cam_from_world.translation = -(image.cam_from_world.rotation * center);
  }
  return walk;
}

TEST(ModelComparison, FlagsNearlyCollinearCenters) {
  std::mt19937_64 rng = test::TestRng();
  Reconstruction walk = NarrowWalk(rng);
  const ModelComparison c = Compare(Transformed(walk, Sim3d(2, test::RandomRotation(rng), Eigen::Vector3d(1, 2, 3))),
                                    walk, AlignmentMode::kSim3);
  EXPECT_TRUE(c.centers_nearly_collinear);
  EXPECT_LT(c.max_rotation_error_deg, 1e-6);  // Noise-free, so still exact.
}

// Centres 1% of the spacing off, on a walk 0.05 wide: the centres alone
// would set the rotation about the walk's line to within about 10 degrees;
// the orientations (exact here) set it, so the rotation errors stay at the
// size the centre noise gives the other two axes.
TEST(ModelComparison, NearlyCollinearCentersTakeTheRotationAboutTheLineFromOrientations) {
  std::mt19937_64 rng = test::TestRng();
  Reconstruction walk = NarrowWalk(rng);
  Reconstruction model = walk;
  for (auto& [id, image] : model.images) {
    const Eigen::Vector3d noise = test::UniformVector3(rng, {-0.01, -0.01, -0.01}, {0.01, 0.01, 0.01});
    image.cam_from_world.translation = -(image.cam_from_world.rotation * (image.CenterInWorld() + noise));
  }
  const ModelComparison c = Compare(Transformed(model, Sim3d(2, test::RandomRotation(rng), Eigen::Vector3d(1, 2, 3))),
                                    walk, AlignmentMode::kSim3);
  EXPECT_TRUE(c.centers_nearly_collinear);
  EXPECT_LT(c.max_rotation_error_deg, 0.3);
  EXPECT_LT(c.max_center_error, 0.03);
}

TEST(ModelComparison, PoseAucMatchesTheBenchmarksFormula) {
  // errors [0, 0.5, 1.5, inf]: recall 1/4 at 0, 2/4 at 0.5; at t = 1 the area
  // is 0.5 (0.25 + 0.5) 0.5 + 0.5 * 0.5 = 0.4375 (np.trapz of the benchmarks).
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> auc = PoseAuc({1.5, inf, 0.5, 0}, {1, 2, 5});
  ASSERT_EQ(auc.size(), 3u);
  EXPECT_NEAR(auc[0], 0.4375, 1e-15);
  // t = 2: (0.1875 + 0.5 (0.5 + 0.75) 1 + 0.75 * 0.5) / 2.
  EXPECT_NEAR(auc[1], (0.1875 + 0.625 + 0.375) / 2, 1e-15);
  EXPECT_NEAR(auc[2], (0.1875 + 0.625 + 0.75 * 3.5) / 5, 1e-15);
  EXPECT_EQ(PoseAuc({}, {1})[0], 0);
}

TEST(ModelComparison, UnregisteredImagesCountAgainstAuc) {
  std::mt19937_64 rng = test::TestRng();
  const Reconstruction reference = test::RandomReconstruction(rng, 10, 50);
  Reconstruction model = reference;
  model.images.erase(3);
  model.images.erase(7);
  for (auto& [id, point] : model.points3D) {
    point.track.erase(std::remove_if(point.track.begin(), point.track.end(),
                                     [](const TrackElement& e) { return e.image_id == 3 || e.image_id == 7; }),
                      point.track.end());
  }
  const ModelComparison c = Compare(model, reference, AlignmentMode::kSim3);
  EXPECT_EQ(c.num_common_images, 8u);
  EXPECT_DOUBLE_EQ(c.registered_fraction, 0.8);
  EXPECT_EQ(c.num_pairs, 45u);
  for (const double auc : c.auc) EXPECT_NEAR(auc, 28.0 / 45.0, 1e-9);
}

TEST(ModelComparison, BadInput) {
  std::mt19937_64 rng = test::TestRng();
  const Reconstruction reference = test::RandomReconstruction(rng, 6, 20);
  ModelComparison c;
  std::string error;
  EXPECT_FALSE(CompareModels(Reconstruction(), reference, {}, nullptr, &c, &error));
  EXPECT_NE(error.find("no images"), std::string::npos) << error;
  Reconstruction renamed = reference;
  for (auto& [id, image] : renamed.images) image.name = "other_" + image.name;
  EXPECT_FALSE(CompareModels(renamed, reference, {}, nullptr, &c, &error));
  EXPECT_NE(error.find("no image names in common"), std::string::npos) << error;
  Reconstruction two = reference;
  for (auto& [id, image] : two.images) {
    if (id > 2) image.name = "other_" + image.name;
  }
  EXPECT_FALSE(CompareModels(two, reference, {}, nullptr, &c, &error));
  EXPECT_NE(error.find("at least 3"), std::string::npos) << error;
  ModelComparisonOptions none;
  none.alignment = AlignmentMode::kNone;
  EXPECT_TRUE(CompareModels(two, reference, none, nullptr, &c, &error)) << error;
  EXPECT_EQ(c.num_common_images, 2u);
}

// Point accuracy against the rig's depth: the true points are on the surface;
// moved along their first viewing ray by 0.5% of the surface extent they are
// within 1% but not within 0.1%.
TEST(ModelComparison, PointAccuracyAgainstTrueDepth) {
  const std::string dir = test::RenderedScene();
  RigTruth truth;
  std::string error;
  ASSERT_TRUE(ReadRigTruth(dir, {}, &truth, &error)) << error;
  const Sim3d model_from_reference(0.5, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY())),
                                   Eigen::Vector3d(3, 0, 1));
  const Reconstruction model = Transformed(truth.model, model_from_reference);
  const ModelComparison exact = Compare(model, truth.model, AlignmentMode::kSim3, &truth);
  ASSERT_TRUE(exact.point_accuracy.has_value());
  const PointAccuracy& p = *exact.point_accuracy;
  EXPECT_EQ(p.num_points, truth.model.points3D.size());
  EXPECT_LT(p.median_error, 1e-5 * p.extent);
  EXPECT_GT(p.fraction_within[0], 0.99);

  Reconstruction moved = truth.model;
  Eigen::AlignedBox3d box;
  for (const auto& [id, point] : truth.model.points3D) box.extend(point.xyz);
  const double offset = 0.005 * box.diagonal().norm();
  for (auto& [id, point] : moved.points3D) {
    const Eigen::Vector3d center = moved.images.at(point.track[0].image_id).CenterInWorld();
    point.xyz += offset * (point.xyz - center).normalized();
  }
  const ModelComparison off = Compare(Transformed(moved, model_from_reference), truth.model, AlignmentMode::kSim3, &truth);
  ASSERT_TRUE(off.point_accuracy.has_value());
  EXPECT_LT(off.point_accuracy->fraction_within[0], 0.05);
  EXPECT_GT(off.point_accuracy->fraction_within[1], 0.99);
}

}  // namespace
}  // namespace mvg
