// End-to-end tests of mvg-eval: bad input, outputs, and agreement with
// `colmap model_comparer` (3.8).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "lib/eval/match_scoring.h"
#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "tests/eval/rendered_scene.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

test::CommandResult Eval(const std::string& args) { return test::RunCommand(test::ToolPath("eval") + " " + args); }

// The rig's gt model with known pose errors: camera k (in id order) turned by
// (k + 1) angle_deg about its centre, camera `shifted` moved by `shift`,
// then everything (points too) mapped by model_from_reference.
Reconstruction PerturbedModel(const Reconstruction& truth, const Sim3d& model_from_reference, double angle_deg,
                              double shift = 0, int shifted = -1) {
  Reconstruction model = truth;
  int k = 0;
  for (auto& [id, image] : model.images) {
    const Eigen::Vector3d axis = Eigen::Vector3d::Unit(k % 3);
    const Eigen::Vector3d center = image.CenterInWorld() + (k == shifted ? shift : 0.0) * Eigen::Vector3d::UnitY();
    const Eigen::Quaterniond rotation =
        (Eigen::Quaterniond(Eigen::AngleAxisd((k + 1) * angle_deg * M_PI / 180, axis)) * image.cam_from_world.rotation)
            .normalized();
    image.cam_from_world = model_from_reference.TransformCamFromWorld(Rigid3d(rotation, -(rotation * center)));
    ++k;
  }
  for (auto& [id, point] : model.points3D) point.xyz = model_from_reference * point.xyz;
  return model;
}

std::string WriteModel(const Reconstruction& model, const std::string& dir) {
  std::string error;
  test::RunCommand("mkdir -p " + dir);
  EXPECT_TRUE(WriteColmapModel(model, dir, ModelFormat::kText, &error)) << error;
  return dir;
}

nlohmann::json ReadJson(const std::string& path) { return nlohmann::json::parse(test::ReadFile(path)); }

TEST(MvgEval, ModelsWritesJsonCsvAndPlots) {
  const std::string scene = test::RenderedScene();
  Reconstruction truth;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(scene + "/gt", &truth, &error)) << error;
  const std::string dir = test::MakeTempDir();
  const Sim3d model_from_reference(2.5, Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 2, 3).normalized())),
                                   Eigen::Vector3d(1, -4, 2));
  const std::string model = WriteModel(PerturbedModel(truth, model_from_reference, 0), dir + "/model");
  const test::CommandResult result = Eval("models --model " + model + " --reference " + scene + "/gt --json " + dir +
                                          "/eval.json --csv " + dir + "/images.csv --plots " + dir + "/plots");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.err.find("AUC"), std::string::npos) << result.err;
  const nlohmann::json json = ReadJson(dir + "/eval.json");
  EXPECT_EQ(json.at("registered").get<int>(), 6);
  EXPECT_LT(json.at("median_rotation_error_deg").get<double>(), 1e-8);
  EXPECT_LT(json.at("median_center_error").get<double>(), 1e-8);
  for (const char* key : {"1", "2", "5", "10"}) EXPECT_NEAR(json.at("auc").at(key).get<double>(), 1.0, 1e-9) << key;
  EXPECT_NEAR(json.at("reference_from_model").at("scale").get<double>(), 1 / 2.5, 1e-12);
  // The reference is the rig's gt/: point accuracy against its depth maps.
  EXPECT_GT(json.at("point_accuracy").at("fraction_within").at("0.001").get<double>(), 0.99);
  EXPECT_EQ(json.at("images").size(), 6u);
  std::istringstream csv(test::ReadFile(dir + "/images.csv"));
  std::string line;
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  EXPECT_EQ(lines, 2 + 6);  // Comment, header, one row an image.
  for (const char* png : {"rotation_errors.png", "center_errors.png", "auc.png", "cameras_topdown.png"}) {
    EXPECT_GT(test::ReadFile(dir + "/plots/" + png).size(), 1000u) << png;
  }
}

TEST(MvgEval, BadInput) {
  const std::string scene = test::RenderedScene();
  const std::string dir = test::MakeTempDir();
  const std::string gt = scene + "/gt";
  const auto expect_error = [&](const std::string& args, int code, const std::string& text) {
    const test::CommandResult result = Eval(args);
    EXPECT_EQ(result.exit_code, code) << args << "\n" << result.err;
    EXPECT_NE(result.err.find(text), std::string::npos) << args << "\n" << result.err;
  };
  expect_error("models --model " + dir + "/missing --reference " + gt, 1, "missing");
  test::RunCommand("mkdir -p " + dir + "/empty");
  expect_error("models --model " + dir + "/empty --reference " + gt, 1, "no COLMAP model");
  Reconstruction truth;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(gt, &truth, &error)) << error;
  Reconstruction renamed = truth, two = truth, none = truth;
  for (auto& [id, image] : renamed.images) image.name = "x" + image.name;
  for (auto& [id, image] : two.images) {
    if (id > 2) image.name = "x" + image.name;
  }
  none.images.clear();
  none.points3D.clear();
  expect_error("models --model " + WriteModel(renamed, dir + "/renamed") + " --reference " + gt, 1,
               "no image names in common");
  expect_error("models --model " + WriteModel(two, dir + "/two") + " --reference " + gt, 1, "at least 3");
  expect_error("models --model " + WriteModel(none, dir + "/none") + " --reference " + gt, 1, "no images");
  expect_error("models --model " + gt, 2, "--reference");
  expect_error("models --model " + gt + " --reference " + gt + " --align affine", 2, "affine");
  expect_error("matches --gt " + scene, 2, "exactly one of");  // usage: exit 2
  expect_error("matches --matches " + dir + "/none.txt --gt " + scene, 1, "none.txt");
  EXPECT_EQ(test::RunCommand("ls " + dir + " | grep -c json").out, "0\n");
}

TEST(MvgEval, MatchesScoresTrueTracksAndWrongOnes) {
  const std::string scene = test::RenderedScene();
  Reconstruction truth;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(scene + "/gt", &truth, &error)) << error;
  FeatureMatches features = TrueTrackMatches(truth);
  // One wrong match per pair: its second keypoint replaced by another's.
  size_t total = 0;
  for (ImagePairMatches& pair : features.pairs) {
    total += pair.matches.size();
    pair.matches[0].point2D_idx2 = pair.matches[pair.matches.size() / 2].point2D_idx2;
  }
  const std::string dir = test::MakeTempDir();
  ASSERT_TRUE(WriteFeatureMatches(features, dir + "/matches.bin", &error)) << error;
  // Geometries whose inliers leave the wrong match out: all verified ones correct.
  std::vector<TwoViewGeometry> geometries;
  size_t num_inliers = 0;
  for (const ImagePairMatches& pair : features.pairs) {
    TwoViewGeometry geometry;
    geometry.image_id1 = pair.image_id1;
    geometry.image_id2 = pair.image_id2;
    geometry.config = TwoViewConfig::kCalibrated;
    geometry.inlier_matches.assign(pair.matches.begin() + 1, pair.matches.end());
    num_inliers += geometry.inlier_matches.size();
    geometries.push_back(geometry);
  }
  ASSERT_TRUE(WriteTwoViewGeometries(geometries, dir + "/geometries.txt", &error)) << error;
  const test::CommandResult result = Eval("matches --matches " + dir + "/matches.bin --geometries " + dir +
                                          "/geometries.txt --gt " + scene + " --json " + dir +
                                          "/score.json --threads 2");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const nlohmann::json json = ReadJson(dir + "/score.json");
  EXPECT_EQ(json.at("matches").at("matches").get<size_t>(), total);
  EXPECT_EQ(json.at("matches").at("correct").get<size_t>(), total - features.pairs.size());
  EXPECT_EQ(json.at("matches").at("pairs").size(), features.pairs.size());
  EXPECT_EQ(json.at("verified").at("matches").get<size_t>(), num_inliers);
  EXPECT_EQ(json.at("verified").at("correct").get<size_t>(), num_inliers);
  EXPECT_DOUBLE_EQ(json.at("verified").at("precision").get<double>(), 1.0);
}

// Per-image rotation and centre errors agree with COLMAP 3.8's model_comparer
// (errors.csv: rotation error deg, translation error, projection-centre
// error per common image) on a model with known similarity and pose noise.
// model_comparer aligns input_path2 onto input_path1 and measures in 1's
// units, so the reference is input_path1. Its alignment is the similarity of
// one 3-image RANSAC sample (3.8's LO step keeps the sample's model when the
// refit does not raise the inlier count, as far as we can tell: with 0.3 deg
// and 2 cm of noise on every camera it reported 0.36-0.42 deg where the noise
// and our all-inlier fit give 0.30), so on noisy centres it depends on the
// sample; here the centres are exact but for one camera moved far off,
// which both reject, and every figure is determined.
TEST(MvgEval, AgreesWithColmapModelComparer) {
  ASSERT_TRUE(test::HaveColmap()) << "colmap 3.8 is installed by scripts/install-deps";
  // Orbit: camera centres on a circle pin the alignment down (a forward walk
  // is nearly a line, about which a centre-based alignment is ill-conditioned).
  const std::string scene = test::RenderedScene("orbit");
  Reconstruction truth;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(scene + "/gt", &truth, &error)) << error;
  const std::string dir = test::MakeTempDir();
  const Sim3d model_from_reference(1.7, Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ())),
                                   Eigen::Vector3d(0.5, 0.2, -1));
  const std::string model = WriteModel(PerturbedModel(truth, model_from_reference, 0.1, 1.5, 2), dir + "/model");
  test::RunCommand("mkdir -p " + dir + "/colmap");
  const test::CommandResult colmap = test::RunCommand("colmap model_comparer --input_path1 " + scene +
                                                      "/gt --input_path2 " + model + " --output_path " + dir +
                                                      "/colmap");
  ASSERT_EQ(colmap.exit_code, 0) << colmap.err;
  std::vector<std::array<double, 3>> colmap_errors;
  std::istringstream csv(test::ReadFile(dir + "/colmap/errors.csv"));
  std::string line;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::array<double, 3> row;
    char comma;
    std::istringstream fields(line);
    fields >> row[0] >> comma >> row[1] >> comma >> row[2];
    colmap_errors.push_back(row);
  }
  const test::CommandResult ours =
      Eval("models --model " + model + " --reference " + scene + "/gt --json " + dir + "/eval.json");
  ASSERT_EQ(ours.exit_code, 0) << ours.err;
  const nlohmann::json json = ReadJson(dir + "/eval.json");
  ASSERT_EQ(colmap_errors.size(), json.at("images").size());
  for (size_t i = 0; i < colmap_errors.size(); ++i) {
    const nlohmann::json& image = json.at("images")[i];
    EXPECT_NEAR(image.at("rotation_error_deg").get<double>(), colmap_errors[i][0], 1e-6) << i;
    EXPECT_NEAR(image.at("center_error").get<double>(), colmap_errors[i][2], 1e-6) << i;
    EXPECT_NEAR(image.at("rotation_error_deg").get<double>(), 0.1 * (i + 1), 1e-9) << i;
    EXPECT_NEAR(image.at("center_error").get<double>(), i == 2 ? 1.5 : 0.0, 1e-9) << i;
  }
}

}  // namespace
}  // namespace mvg
