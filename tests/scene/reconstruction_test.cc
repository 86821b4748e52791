#include "lib/scene/reconstruction.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace mvg {
namespace {

TEST(Reconstruction, RandomReconstructionIsConsistentWithZeroError) {
  auto rng = test::TestRng();
  const Reconstruction reconstruction = test::RandomReconstruction(rng, 6, 200);
  EXPECT_EQ(reconstruction.Validate(), "");
  const ReconstructionStats stats = reconstruction.ComputeStats();
  EXPECT_EQ(stats.num_images, 6u);
  EXPECT_GT(stats.num_points3D, 100u);
  EXPECT_LT(stats.mean_reprojection_error_px, 1e-9);
  EXPECT_NEAR(stats.mean_track_length * stats.num_points3D, double(stats.num_observations), 1e-6);
  EXPECT_NEAR(stats.mean_observations_per_image * stats.num_images, double(stats.num_observations), 1e-6);
}

TEST(Reconstruction, StatsOnHandMadeModel) {
  Reconstruction r;
  r.cameras[1] = Camera::Create(1, CameraModelId::kSimplePinhole, 100, 100, {100, 50, 50});
  for (image_t id : {1, 2}) {
    Image image;
    image.image_id = id;
    image.camera_id = 1;
    image.name = "i" + std::to_string(id);
    image.cam_from_world.translation = Eigen::Vector3d(id == 1 ? 0 : -1, 0, 0);
    image.points2D.resize(3);
    r.images[id] = image;
  }
  // Point at (0, 0, 10): projects to (50, 50) in image 1, (40, 50) in image 2.
  r.images[1].points2D[0].xy = Eigen::Vector2d(50, 50);
  r.images[2].points2D[1].xy = Eigen::Vector2d(41, 50);  // 1 px off.
  r.AddPoint3D(Eigen::Vector3d(0, 0, 10), {{1, 0}, {2, 1}});
  ASSERT_EQ(r.Validate(), "");
  const ReconstructionStats stats = r.ComputeStats();
  EXPECT_EQ(stats.num_observations, 2u);
  EXPECT_DOUBLE_EQ(stats.mean_track_length, 2.0);
  EXPECT_DOUBLE_EQ(stats.mean_observations_per_image, 1.0);
  EXPECT_NEAR(stats.mean_reprojection_error_px, 0.5, 1e-12);
  r.UpdatePointErrors();
  EXPECT_NEAR(r.points3D.begin()->second.error, 0.5, 1e-12);
}

TEST(Reconstruction, CheckFindsEveryKindOfDanglingReference) {
  auto rng = test::TestRng();
  const Reconstruction good = test::RandomReconstruction(rng, 4, 50);
  ASSERT_EQ(good.Validate(), "");
  auto expect_problem = [](const Reconstruction& r, const std::string& fragment) {
    const auto problems = r.Problems();
    ASSERT_FALSE(problems.empty()) << fragment;
    bool found = false;
    for (const auto& p : problems) found |= p.find(fragment) != std::string::npos;
    EXPECT_TRUE(found) << fragment << " not in: " << problems.front();
  };
  {
    Reconstruction r = good;
    r.images.begin()->second.camera_id = 77;
    expect_problem(r, "missing camera 77");
  }
  {
    Reconstruction r = good;
    r.points3D.begin()->second.track.push_back({999, 0});
    expect_problem(r, "refers to missing image");
  }
  {
    Reconstruction r = good;
    r.points3D.begin()->second.track.push_back({r.images.begin()->first, 100000});
    expect_problem(r, "refers to missing point2D");
  }
  {
    Reconstruction r = good;
    auto& track = r.points3D.begin()->second.track;
    track.push_back(track.front());
    expect_problem(r, "duplicated");
  }
  {
    Reconstruction r = good;
    const point3D_t id = r.points3D.begin()->first;
    r.points3D.erase(id);  // 2D points still refer to it.
    expect_problem(r, "refers to missing point3D");
  }
  {
    Reconstruction r = good;
    r.points3D.begin()->second.track.pop_back();  // The 2D point still refers to the point.
    expect_problem(r, "whose track does not contain it");
  }
  {
    Reconstruction r = good;
    r.points3D.begin()->second.xyz.x() = std::numeric_limits<double>::infinity();
    expect_problem(r, "not finite");
  }
}

TEST(Reconstruction, DeletePoint3DUnlinksObservations) {
  auto rng = test::TestRng();
  Reconstruction r = test::RandomReconstruction(rng, 4, 30);
  const point3D_t id = r.points3D.begin()->first;
  const TrackElement element = r.points3D.begin()->second.track.front();
  r.DeletePoint3D(id);
  EXPECT_FALSE(r.points3D.count(id));
  EXPECT_FALSE(r.images.at(element.image_id).points2D[element.point2D_idx].HasPoint3D());
  EXPECT_EQ(r.Validate(), "");
}

TEST(Reconstruction, EqualityReportsDifferences) {
  auto rng = test::TestRng();
  const Reconstruction a = test::RandomReconstruction(rng, 3, 20);
  Reconstruction b = a;
  std::vector<std::string> differences;
  EXPECT_TRUE(ReconstructionsEqual(a, b, 0, &differences));
  b.points3D.begin()->second.xyz.x() += 1e-9;
  EXPECT_FALSE(ReconstructionsEqual(a, b, 0, &differences));
  differences.clear();
  EXPECT_TRUE(ReconstructionsEqual(a, b, 1e-6, &differences));
}

TEST(Reconstruction, UnregisteredImagesAreKeptButLeftOutOfModelFiles) {
  auto rng = test::TestRng();
  Reconstruction r = test::RandomReconstruction(rng, 4, 50);
  // A fifth image the mapper knows but has not posed: keypoints, no points3D.
  test::AddUnregisteredImage(&r, 99, 7);
  EXPECT_EQ(r.Validate(), "");
  const ReconstructionStats stats = r.ComputeStats();
  EXPECT_EQ(stats.num_images, 5u);
  EXPECT_EQ(stats.num_registered_images, 4u);
  EXPECT_EQ(r.NumRegisteredImages(), 4u);
  Reconstruction storage;
  const Reconstruction& registered = r.RegisteredOnly(&storage);
  EXPECT_EQ(&registered, &storage);
  EXPECT_EQ(registered.images.size(), 4u);
  EXPECT_EQ(registered.points3D.size(), r.points3D.size());
  const Reconstruction all_registered = registered;
  EXPECT_EQ(&all_registered.RegisteredOnly(&storage), &all_registered);  // No copy when nothing is left out.

  // An unregistered image may not observe a point3D.
  const auto& [point3D_id, point3D] = *r.points3D.begin();
  const TrackElement element = point3D.track.front();
  r.images[element.image_id].registered = false;
  const std::vector<std::string> problems = r.Problems();
  ASSERT_FALSE(problems.empty());
  EXPECT_NE(problems.front().find("is not registered"), std::string::npos) << problems.front();
  (void)point3D_id;
}

}  // namespace
}  // namespace mvg
