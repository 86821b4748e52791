#include "lib/io/colmap_database.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <set>

#include "lib/io/colmap_model.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

// A database of 3 images on 2 cameras: one with shapes and 128-byte
// descriptors, one with shapes only, one with neither; three pairs, one given
// with the larger id first, one without matches; two geometries, one swapped.
ColmapDatabase SmallDatabase(std::mt19937_64& rng) {
  ColmapDatabase db;
  db.cameras[1] = Camera::Create(1, CameraModelId::kPinhole, 640, 480, {500, 510, 320, 240});
  db.cameras[4] = Camera::Create(4, CameraModelId::kOpenCV, 800, 600, {700, 701, 400, 300, -0.1, 0.01, 1e-3, -2e-3});
  db.cameras_with_prior_focal_length.insert(4);
  const auto add_image = [&](image_t id, camera_t camera_id, bool shape, uint32_t dim, int n) {
    ImageKeypoints& image = db.features.images[id];
    image.image_id = id;
    image.camera_id = camera_id;
    image.name = "dir/img_" + std::to_string(id) + ".jpg";
    image.has_shape = shape;
    image.descriptor_dim = dim;
    for (int k = 0; k < n; ++k) {
      // Values a float32 holds exactly, so the round trip is bit-exact.
      Keypoint keypoint;
      keypoint.xy = test::UniformVector2(rng, {0, 0}, {640, 480}).cast<float>().cast<double>();
      if (shape) {
        keypoint.scale = static_cast<float>(test::Uniform(rng, 1, 20));
        keypoint.orientation = static_cast<float>(test::Uniform(rng, -3, 3));
      }
      image.keypoints.push_back(keypoint);
      for (uint32_t d = 0; d < dim; ++d) image.descriptors.push_back(static_cast<uint8_t>(rng() % 256));
    }
  };
  add_image(1, 1, true, 128, 50);
  add_image(2, 4, true, 0, 40);
  add_image(5, 1, false, 0, 30);
  const auto random_matches = [&](image_t a, image_t b, int n) {
    std::vector<FeatureMatch> matches;
    for (int k = 0; k < n; ++k) {
      matches.push_back({static_cast<uint32_t>(rng() % db.features.images.at(a).keypoints.size()),
                         static_cast<uint32_t>(rng() % db.features.images.at(b).keypoints.size())});
    }
    return matches;
  };
  db.features.pairs.push_back({1, 2, random_matches(1, 2, 20)});
  db.features.pairs.push_back({5, 2, random_matches(5, 2, 15)});
  db.features.pairs.push_back({1, 5, {}});
  TwoViewGeometry g12;
  g12.image_id1 = 1;
  g12.image_id2 = 2;
  g12.config = TwoViewConfig::kCalibrated;
  g12.E = Eigen::Matrix3d::Random();
  g12.F = Eigen::Matrix3d::Random();
  g12.H = Eigen::Matrix3d::Random();
  g12.cam2_from_cam1 = test::RandomRigid3d(rng);
  g12.inlier_matches = std::vector<FeatureMatch>(db.features.pairs[0].matches.begin(),
                                                 db.features.pairs[0].matches.begin() + 12);
  TwoViewGeometry g52 = g12;
  g52.image_id1 = 5;
  g52.image_id2 = 2;
  g52.config = TwoViewConfig::kPlanar;
  g52.cam2_from_cam1 = test::RandomRigid3d(rng);
  g52.inlier_matches = db.features.pairs[1].matches;
  db.geometries = {g12, g52};
  return db;
}

ColmapDatabase WriteAndRead(const ColmapDatabase& db, const std::string& path) {
  std::string error;
  EXPECT_TRUE(WriteColmapDatabase(db, path, &error)) << error;
  ColmapDatabase read;
  EXPECT_TRUE(ReadColmapDatabase(path, &read, &error)) << error;
  return read;
}

void ExpectSameImages(const FeatureMatches& a, const FeatureMatches& b) {
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, image] : a.images) {
    const ImageKeypoints& other = b.images.at(id);
    EXPECT_EQ(image.name, other.name);
    EXPECT_EQ(image.camera_id, other.camera_id);
    EXPECT_EQ(image.has_shape, other.has_shape) << image.name;
    EXPECT_EQ(image.descriptor_dim, other.descriptor_dim) << image.name;
    EXPECT_EQ(image.descriptors, other.descriptors) << image.name;
    ASSERT_EQ(image.keypoints.size(), other.keypoints.size());
    for (size_t k = 0; k < image.keypoints.size(); ++k) {
      EXPECT_EQ(image.keypoints[k].xy, other.keypoints[k].xy);
      EXPECT_EQ(image.keypoints[k].scale, other.keypoints[k].scale);
      EXPECT_EQ(image.keypoints[k].orientation, other.keypoints[k].orientation);
    }
  }
}

TEST(ColmapDatabase, PairIdsAreColmaps) {
  EXPECT_EQ(ColmapPairId(1, 2), 2147483649u);
  EXPECT_EQ(ColmapPairId(2, 1), 2147483649u);
  EXPECT_EQ(ColmapPairId(7, 300), uint64_t{7} * 2147483647u + 300u);
  EXPECT_EQ(ColmapPairIdToImages(ColmapPairId(300, 7)), std::make_pair(image_t{7}, image_t{300}));
}

TEST(ColmapDatabase, RoundTrip) {
  std::mt19937_64 rng = test::TestRng();
  const ColmapDatabase db = SmallDatabase(rng);
  const std::string dir = test::MakeTempDir();
  const ColmapDatabase read = WriteAndRead(db, dir + "/database.db");
  ASSERT_EQ(read.cameras.size(), 2u);
  for (const auto& [id, camera] : db.cameras) {
    EXPECT_EQ(read.cameras.at(id).model_id, camera.model_id);
    EXPECT_EQ(read.cameras.at(id).width, camera.width);
    EXPECT_EQ(read.cameras.at(id).height, camera.height);
    EXPECT_EQ(read.cameras.at(id).params, camera.params);
  }
  EXPECT_EQ(read.cameras_with_prior_focal_length, db.cameras_with_prior_focal_length);
  ExpectSameImages(db.features, read.features);

  // Pairs come back in pair_id order with the smaller id first, columns swapped.
  ASSERT_EQ(read.features.pairs.size(), 3u);
  EXPECT_EQ(read.features.pairs[0].image_id1, 1u);
  EXPECT_EQ(read.features.pairs[0].image_id2, 2u);
  EXPECT_EQ(read.features.pairs[0].matches, db.features.pairs[0].matches);
  EXPECT_EQ(read.features.pairs[1].image_id2, 5u);
  EXPECT_TRUE(read.features.pairs[1].matches.empty());
  EXPECT_EQ(read.features.pairs[2].image_id1, 2u);
  EXPECT_EQ(read.features.pairs[2].image_id2, 5u);
  ASSERT_EQ(read.features.pairs[2].matches.size(), db.features.pairs[1].matches.size());
  for (size_t k = 0; k < read.features.pairs[2].matches.size(); ++k) {
    EXPECT_EQ(read.features.pairs[2].matches[k].point2D_idx1, db.features.pairs[1].matches[k].point2D_idx2);
    EXPECT_EQ(read.features.pairs[2].matches[k].point2D_idx2, db.features.pairs[1].matches[k].point2D_idx1);
  }

  ASSERT_EQ(read.geometries.size(), 2u);
  const TwoViewGeometry& g12 = read.geometries[0];
  EXPECT_EQ(g12.config, TwoViewConfig::kCalibrated);
  EXPECT_EQ(g12.E, db.geometries[0].E);
  EXPECT_EQ(g12.F, db.geometries[0].F);
  EXPECT_EQ(g12.H, db.geometries[0].H);
  EXPECT_EQ(g12.inlier_matches, db.geometries[0].inlier_matches);
  EXPECT_LT((g12.cam2_from_cam1.ToMatrix() - db.geometries[0].cam2_from_cam1.ToMatrix()).norm(), test::kTolerance);
  // (5, 2) is stored as (2, 5): F and E transposed, H inverted, pose inverted.
  const TwoViewGeometry& g25 = read.geometries[1];
  const TwoViewGeometry& g52 = db.geometries[1];
  EXPECT_EQ(g25.image_id1, 2u);
  EXPECT_EQ(g25.image_id2, 5u);
  EXPECT_EQ(g25.config, TwoViewConfig::kPlanar);
  EXPECT_EQ(g25.F, g52.F.transpose());
  EXPECT_EQ(g25.E, g52.E.transpose());
  EXPECT_LT((g25.H - g52.H.inverse()).norm(), test::kLooseTolerance);
  EXPECT_LT((g25.cam2_from_cam1.ToMatrix() - g52.cam2_from_cam1.Inverse().ToMatrix()).norm(), test::kLooseTolerance);
  ASSERT_EQ(g25.inlier_matches.size(), g52.inlier_matches.size());
  EXPECT_EQ(g25.inlier_matches[0].point2D_idx1, g52.inlier_matches[0].point2D_idx2);

  // Once in COLMAP's order, a second round trip is exact.
  const ColmapDatabase again = WriteAndRead(read, dir + "/again.db");
  ExpectSameImages(read.features, again.features);
  ASSERT_EQ(again.features.pairs.size(), read.features.pairs.size());
  for (size_t p = 0; p < again.features.pairs.size(); ++p) {
    EXPECT_EQ(again.features.pairs[p].matches, read.features.pairs[p].matches);
  }
  for (size_t g = 0; g < again.geometries.size(); ++g) {
    EXPECT_EQ(again.geometries[g].H, read.geometries[g].H);
    EXPECT_EQ(again.geometries[g].cam2_from_cam1.translation, read.geometries[g].cam2_from_cam1.translation);
    EXPECT_EQ(again.geometries[g].inlier_matches, read.geometries[g].inlier_matches);
  }
  // A rewrite replaces the file.
  WriteAndRead(db, dir + "/database.db");
}

void ExecSql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* message = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message), SQLITE_OK) << (message ? message : "");
  sqlite3_free(message);
  sqlite3_close(db);
}

int64_t QueryInt(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr), SQLITE_OK) << sql;
  int64_t value = -1;
  if (sqlite3_step(stmt) == SQLITE_ROW) value = sqlite3_column_int64(stmt, 0);
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return value;
}

TEST(ColmapDatabase, BadInput) {
  std::mt19937_64 rng = test::TestRng();
  const ColmapDatabase db = SmallDatabase(rng);
  const std::string dir = test::MakeTempDir();
  ColmapDatabase read;
  std::string error;
  EXPECT_FALSE(ReadColmapDatabase(dir + "/missing.db", &read, &error));
  EXPECT_NE(error.find("missing.db"), std::string::npos) << error;
  test::WriteFile(dir + "/text.db", "not a database\n");
  EXPECT_FALSE(ReadColmapDatabase(dir + "/text.db", &read, &error));
  EXPECT_NE(error.find("text.db"), std::string::npos) << error;

  const auto corrupt = [&](const std::string& name, const std::string& sql, const std::string& expected) {
    const std::string path = dir + "/" + name + ".db";
    ASSERT_TRUE(WriteColmapDatabase(db, path, &error)) << error;
    ExecSql(path, sql);
    EXPECT_FALSE(ReadColmapDatabase(path, &read, &error)) << name;
    EXPECT_NE(error.find(expected), std::string::npos) << name << ": " << error;
  };
  corrupt("short_keypoints", "UPDATE keypoints SET rows = 51 WHERE image_id = 1", "keypoints image_id 1");
  corrupt("bad_cols", "UPDATE keypoints SET cols = 3, rows = 40 * 4 / 3 WHERE image_id = 2", "columns");
  corrupt("descriptor_rows", "UPDATE descriptors SET rows = 49, data = substr(data, 1, 49 * 128)", "49 descriptors");
  corrupt("model", "UPDATE cameras SET model = 99 WHERE camera_id = 4", "unknown camera model 99");
  corrupt("params", "UPDATE cameras SET params = substr(params, 1, 24) WHERE camera_id = 1", "3 params");
  corrupt("match_index", "UPDATE matches SET data = zeroblob(0), rows = 0 WHERE pair_id = 2147483649;"
                         "UPDATE two_view_geometries SET rows = 1, data = x'ffff000000000000' WHERE pair_id = 2147483649",
          "out of range");
  corrupt("unknown_image", "DELETE FROM images WHERE image_id = 5", "image_id 5");

  // Writing: an image whose camera is missing; nothing is left behind.
  ColmapDatabase no_camera = db;
  no_camera.cameras.erase(4);
  EXPECT_FALSE(WriteColmapDatabase(no_camera, dir + "/out.db", &error));
  EXPECT_NE(error.find("camera 4"), std::string::npos) << error;
  EXPECT_EQ(test::RunCommand("ls " + dir + " | grep -c out.db").out, "0\n");
  ColmapDatabase bad_match = db;
  bad_match.features.pairs[0].matches[0].point2D_idx1 = 1000;
  EXPECT_FALSE(WriteColmapDatabase(bad_match, dir + "/out.db", &error));
  EXPECT_EQ(test::RunCommand("ls " + dir + " | grep -c out.db").out, "0\n");
}

// The real COLMAP 3.8: its database reads into ours and back out unchanged,
// and `colmap mapper` reconstructs every view from the database we write.
TEST(ColmapDatabase, ColmapsDatabaseReadsAndOursMaps) {
  ASSERT_TRUE(test::HaveColmap()) << "colmap 3.8 is installed by scripts/install-deps";
  const std::string dir = test::MakeTempDir();
  const std::string scene = dir + "/scene";
  test::CommandResult result = test::RunCommand(test::ToolPath("render") +
                                          " --trajectory forward --views 5 --image-size 400x300 --seed 5 --supersample 1 --texture-size 1024 -q --out " + scene);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string colmap_db = dir + "/colmap.db";
  result = test::RunCommand("colmap feature_extractor --database_path " + colmap_db + " --image_path " + scene +
                            "/images --ImageReader.single_camera 1 --ImageReader.camera_model PINHOLE "
                            "--SiftExtraction.use_gpu 0 --SiftExtraction.num_threads 2 && "
                            "colmap exhaustive_matcher --database_path " + colmap_db +
                            " --SiftMatching.use_gpu 0 --SiftMatching.num_threads 2");
  ASSERT_EQ(result.exit_code, 0) << result.err;

  ColmapDatabase db;
  std::string error;
  ASSERT_TRUE(ReadColmapDatabase(colmap_db, &db, &error)) << error;
  ASSERT_EQ(db.cameras.size(), 1u);
  EXPECT_EQ(db.cameras.begin()->second.model_id, CameraModelId::kPinhole);
  EXPECT_EQ(db.cameras.begin()->second.width, 400u);
  ASSERT_EQ(db.features.images.size(), 5u);
  EXPECT_EQ(db.features.Validate(), "");
  size_t num_keypoints = 0;
  std::set<std::string> names;
  for (const auto& [id, image] : db.features.images) {
    names.insert(image.name);  // COLMAP numbers images in extraction order.
    EXPECT_TRUE(image.has_shape);
    EXPECT_EQ(image.descriptor_dim, 128u);
    EXPECT_GT(image.keypoints.size(), 200u);
    num_keypoints += image.keypoints.size();
    for (const Keypoint& keypoint : image.keypoints) {
      ASSERT_TRUE(keypoint.xy.x() >= 0 && keypoint.xy.x() <= 400 && keypoint.xy.y() >= 0 && keypoint.xy.y() <= 300);
      ASSERT_GT(keypoint.scale, 0.5);
    }
  }
  EXPECT_EQ(names, std::set<std::string>({"000001.png", "000002.png", "000003.png", "000004.png", "000005.png"}));
  EXPECT_EQ(db.features.pairs.size(), 10u);
  ASSERT_FALSE(db.geometries.empty());
  for (const TwoViewGeometry& geometry : db.geometries) {
    if (geometry.inlier_matches.empty()) continue;
    // Verified: a model was found (3.8 stores no relative pose by default).
    EXPECT_GE(static_cast<int>(geometry.config), static_cast<int>(TwoViewConfig::kCalibrated))
        << TwoViewConfigName(geometry.config);
    // F is row-major and oriented image 1 -> 2: x2^T F x1 = 0 on the inliers
    // (median Sampson distance under a pixel; transposed it would not be).
    std::vector<double> sampson;
    for (const FeatureMatch& match : geometry.inlier_matches) {
      const Eigen::Vector3d x1 = db.features.images.at(geometry.image_id1).keypoints[match.point2D_idx1].xy.homogeneous();
      const Eigen::Vector3d x2 = db.features.images.at(geometry.image_id2).keypoints[match.point2D_idx2].xy.homogeneous();
      const Eigen::Vector3d Fx1 = geometry.F * x1, Ftx2 = geometry.F.transpose() * x2;
      sampson.push_back(std::abs(x2.dot(Fx1)) / std::sqrt(Fx1.head<2>().squaredNorm() + Ftx2.head<2>().squaredNorm()));
    }
    std::nth_element(sampson.begin(), sampson.begin() + sampson.size() / 2, sampson.end());
    EXPECT_LT(sampson[sampson.size() / 2], 1.0) << geometry.image_id1 << " " << geometry.image_id2;
  }
  // Counts straight from SQLite agree.
  EXPECT_EQ(QueryInt(colmap_db, "SELECT sum(rows) FROM keypoints"), static_cast<int64_t>(num_keypoints));
  EXPECT_EQ(QueryInt(colmap_db, "SELECT count(*) FROM two_view_geometries"), static_cast<int64_t>(db.geometries.size()));

  // Ours, written from COLMAP's: same positions, matches and geometries.
  const std::string ours = dir + "/ours.db";
  const ColmapDatabase read = WriteAndRead(db, ours);
  for (const auto& [id, image] : db.features.images) {
    const ImageKeypoints& other = read.features.images.at(id);
    ASSERT_EQ(other.keypoints.size(), image.keypoints.size());
    for (size_t k = 0; k < image.keypoints.size(); ++k) {
      ASSERT_EQ(other.keypoints[k].xy, image.keypoints[k].xy);
      ASSERT_NEAR(other.keypoints[k].scale, image.keypoints[k].scale, 1e-5 * image.keypoints[k].scale);
      ASSERT_NEAR(std::remainder(other.keypoints[k].orientation - image.keypoints[k].orientation, 2 * M_PI), 0, 1e-5);
    }
    EXPECT_EQ(other.descriptors, image.descriptors);
  }
  ASSERT_EQ(read.features.pairs.size(), db.features.pairs.size());
  for (size_t p = 0; p < db.features.pairs.size(); ++p) {
    EXPECT_EQ(read.features.pairs[p].matches, db.features.pairs[p].matches);
  }
  ASSERT_EQ(read.geometries.size(), db.geometries.size());
  for (size_t g = 0; g < db.geometries.size(); ++g) {
    EXPECT_EQ(read.geometries[g].config, db.geometries[g].config);
    EXPECT_EQ(read.geometries[g].F, db.geometries[g].F);
    EXPECT_EQ(read.geometries[g].E, db.geometries[g].E);
    EXPECT_EQ(read.geometries[g].H, db.geometries[g].H);
    EXPECT_EQ(read.geometries[g].inlier_matches, db.geometries[g].inlier_matches);
  }

  const std::string sparse = dir + "/sparse";
  result = test::RunCommand("mkdir -p " + sparse + " && colmap mapper --database_path " + ours + " --image_path " +
                            scene + "/images --output_path " + sparse + " --Mapper.num_threads 2");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  Reconstruction model;
  ASSERT_TRUE(ReadColmapModel(sparse + "/0", &model, &error)) << error;
  EXPECT_EQ(model.images.size(), 5u);
  EXPECT_GT(model.points3D.size(), 300u);
}

}  // namespace
}  // namespace mvg
