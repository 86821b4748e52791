// Shared test helpers: seeded randomness, temporary folders, running tools,
// synthetic reconstructions, geometric matchers.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <random>
#include <string>

#include "lib/geometry/rigid3d.h"
#include "lib/scene/reconstruction.h"

namespace mvg::test {

constexpr double kTolerance = 1e-12;
constexpr double kLooseTolerance = 1e-8;

// A generator seeded from the running test's full name, so a failure
// reproduces exactly.
std::mt19937_64 TestRng();

// Uniform in [lo, hi]. Inline, as are the vectors below, because
// tests/robust/synthetic.h and others use them without this library.
inline double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// Never two draws in the arguments of one call: C++ leaves their order
// unspecified (gcc evaluates a call's arguments last to first, clang first to
// last), so the test data, and whether a bar is met, would depend on the
// compiler. Vectors are drawn with these, coordinate by coordinate in the
// order gcc drew them (last first), the data every bar was set on; other
// draws go in statements of their own, in that order.
// Uniform in [lo(i), hi(i)] for each coordinate i.
inline Eigen::Vector2d UniformVector2(std::mt19937_64& rng, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  const double y = Uniform(rng, lo.y(), hi.y());
  return Eigen::Vector2d(Uniform(rng, lo.x(), hi.x()), y);
}
inline Eigen::Vector3d UniformVector3(std::mt19937_64& rng, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const double z = Uniform(rng, lo.z(), hi.z());
  const double y = Uniform(rng, lo.y(), hi.y());
  return Eigen::Vector3d(Uniform(rng, lo.x(), hi.x()), y, z);
}
// Each coordinate from `distribution` (a std::normal_distribution, say).
template <typename Distribution>
Eigen::Vector2d DrawVector2(Distribution& distribution, std::mt19937_64& rng) {
  const double y = distribution(rng);
  return Eigen::Vector2d(distribution(rng), y);
}
Eigen::Quaterniond RandomRotation(std::mt19937_64& rng);
Rigid3d RandomRigid3d(std::mt19937_64& rng, double translation_scale = 1.0);

// A fresh empty folder under the build's temp area, named after the test.
std::string MakeTempDir();

// Runs a shell command; returns its exit status, stdout and stderr.
struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
CommandResult RunCommand(const std::string& command);
// MVG_BIN_DIR/mvg-NAME.
std::string ToolPath(const std::string& name);
// True when `colmap` is on the PATH.
bool HaveColmap();
// MVG_DATA_DIR/relative.
std::string DataPath(const std::string& relative);

// A random but valid reconstruction: `num_images` images of several camera
// models looking at `num_points` points, with noise-free observations plus
// some 2D points without a 3D point.
Reconstruction RandomReconstruction(std::mt19937_64& rng, int num_images, int num_points);

// Adds an image the mapper knows but has not posed (registered = false): the
// camera of the first image, `num_points2D` points observing nothing.
void AddUnregisteredImage(Reconstruction* reconstruction, image_t image_id, size_t num_points2D);

std::string ReadFile(const std::string& path);
void WriteFile(const std::string& path, const std::string& content);

}  // namespace mvg::test
