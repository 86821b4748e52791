#include "tests/test_util.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace mvg::test {

std::mt19937_64 TestRng() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = "mvg";
  if (info) name = std::string(info->test_suite_name()) + "." + info->name();
  // FNV-1a: stable across compilers, unlike std::hash.
  uint64_t seed = 1469598103934665603ull;
  for (char c : name) seed = (seed ^ static_cast<uint8_t>(c)) * 1099511628211ull;
  return std::mt19937_64(seed);
}

Eigen::Quaterniond RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  const double z = normal(rng), y = normal(rng), x = normal(rng), w = normal(rng);  // gcc's order (test_util.h)
  return Eigen::Quaterniond(w, x, y, z).normalized();
}

Rigid3d RandomRigid3d(std::mt19937_64& rng, double translation_scale) {
  const Eigen::Vector3d translation = translation_scale * UniformVector3(rng, -Eigen::Vector3d::Ones(),
                                                                         Eigen::Vector3d::Ones());
  return Rigid3d(RandomRotation(rng), translation);
}

std::string MakeTempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "tmp";
  for (char& c : name) if (c == '/') c = '_';
  const char* base = std::getenv("TMPDIR");
  std::string dir = std::string(base ? base : "/tmp") + "/mvg_test." + std::to_string(getpid()) + "." + name;
  RunCommand("rm -rf '" + dir + "'");
  mkdir(dir.c_str(), 0755);
  return dir;
}

void AddUnregisteredImage(Reconstruction* reconstruction, image_t image_id, size_t num_points2D) {
  Image pending;
  pending.image_id = image_id;
  pending.camera_id = reconstruction->images.begin()->second.camera_id;
  pending.name = "pending" + std::to_string(image_id) + ".png";
  pending.registered = false;
  pending.points2D.resize(num_points2D);
  reconstruction->images[image_id] = pending;
}

std::string ReadFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << file.rdbuf();
  return buffer.str();
}

void WriteFile(const std::string& path, const std::string& content) {
  std::ofstream file(path, std::ios::binary);
  file << content;
}

CommandResult RunCommand(const std::string& command) {
  static int counter = 0;
  const std::string base = "/tmp/mvg_cmd." + std::to_string(getpid()) + "." + std::to_string(counter++);
  const std::string full = "(" + command + ") >" + base + ".out 2>" + base + ".err </dev/null";
  CommandResult result;
  const int status = std::system(full.c_str());
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = ReadFile(base + ".out");
  result.err = ReadFile(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return result;
}

std::string ToolPath(const std::string& name) { return std::string(MVG_BIN_DIR) + "/mvg-" + name; }

bool HaveColmap() { return RunCommand("command -v colmap").exit_code == 0; }

std::string DataPath(const std::string& relative) {
  return std::string(MVG_DATA_DIR) + "/" + relative;
}

Reconstruction RandomReconstruction(std::mt19937_64& rng, int num_images, int num_points) {
  Reconstruction reconstruction;
  const std::array<CameraModelId, 4> models = {CameraModelId::kSimpleRadial, CameraModelId::kPinhole,
                                               CameraModelId::kOpenCV, CameraModelId::kRadial};
  for (int c = 0; c < 2; ++c) {
    Camera camera = Camera::CreateDefault(c + 1, models[c % models.size()], 800 + 100 * c, 1024, 768);
    for (size_t k = camera.NumFocalParams() + 2; k < camera.params.size(); ++k) {
      camera.params[k] = Uniform(rng, -0.01, 0.01);
    }
    reconstruction.cameras[camera.camera_id] = camera;
  }
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < num_points; ++i) {
    points.push_back(UniformVector3(rng, Eigen::Vector3d::Constant(-2), Eigen::Vector3d::Constant(2)));
  }
  for (int i = 0; i < num_images; ++i) {
    Image image;
    image.image_id = i + 1;
    image.camera_id = 1 + i % 2;
    image.name = "image_" + std::to_string(i) + ".png";
    // Cameras on a circle of radius 8 looking at the origin.
    const double angle = 2 * M_PI * i / num_images;
    const Eigen::Vector3d center(8 * std::cos(angle), Uniform(rng, -1, 1), 8 * std::sin(angle));
    const Eigen::Vector3d z = (-center).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d world_from_cam_rotation;
    world_from_cam_rotation << x, y, z;
    image.cam_from_world = Rigid3d(world_from_cam_rotation.transpose(),
                                   -(world_from_cam_rotation.transpose() * center));
    reconstruction.images[image.image_id] = image;
  }
  for (const Eigen::Vector3d& point : points) {
    std::vector<TrackElement> track;
    for (auto& [image_id, image] : reconstruction.images) {
      if (Uniform(rng, 0, 1) < 0.3) continue;
      const auto xy = reconstruction.cameras.at(image.camera_id).ImgFromCam(image.cam_from_world * point);
      if (!xy) continue;
      Point2D point2D;
      point2D.xy = *xy;
      track.push_back({image_id, static_cast<point2D_t>(image.points2D.size())});
      image.points2D.push_back(point2D);
    }
    if (track.size() < 2) continue;
    const point3D_t id = reconstruction.AddPoint3D(
        point, track, {uint8_t(rng() % 256), uint8_t(rng() % 256), uint8_t(rng() % 256)});
    reconstruction.points3D[id].error = Uniform(rng, 0, 1);
  }
  // 2D points without a 3D point, as feature extraction leaves them.
  for (auto& [image_id, image] : reconstruction.images) {
    for (int k = 0; k < 5; ++k) {
      Point2D point2D;
      point2D.xy = UniformVector2(rng, {0, 0}, {1024, 768});
      image.points2D.push_back(point2D);
    }
  }
  return reconstruction;
}

}  // namespace mvg::test
