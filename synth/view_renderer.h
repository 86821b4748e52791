// Renders one view of a Scene through any camera model of lib/camera.
//
// Undistorted pinhole cameras (SIMPLE_PINHOLE, PINHOLE, or any model whose
// distortion parameters are all zero) are rasterized directly at
// `supersample` times the size (f, c scaled by the same factor, which keeps
// COLMAP's pixel convention) and box-filtered down: each output pixel is the
// mean of the s x s samples at (col + (a + 0.5) / s, row + (b + 0.5) / s).
//
// Distorted cameras are rasterized through a virtual pinhole that covers the
// rays of every output sample at no less than `supersample` times the output
// sampling density, and each sample (col + (a + 0.5) / s, ...) is looked up
// bilinearly at the virtual pixel of the ray CamFromImg(sample); the output is
// the mean of its s x s samples. So the image carries exactly the model's
// distortion: a world point X appears at ImgFromCam(cam_from_world * X).
// Rays more than max_half_fov_deg off the optical axis (per image axis) fall
// outside the virtual pinhole; such pixels get the background colour and depth
// 0 (wide fisheye corners).
//
// Depth is exact for every model: the ray through each output pixel centre is
// intersected (in double) with the scene triangle that the rasterizer saw
// there (a triangle-id buffer beside the colour), so that unprojecting a pixel
// centre with its depth lands on the mesh up to float32 rounding.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/io/depth_map.h"
#include "synth/gl_renderer.h"

namespace mvg::synth {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;  // Row-major, top row first, R G B.
};

struct ViewRenderOptions {
  int supersample = 1;            // s: samples per output pixel along each axis.
  double max_half_fov_deg = 80;   // Coverage limit of the virtual pinhole.
  int threads = 2;                // For the resampling; results do not depend on it.
  RenderSettings settings;
};

class ViewRenderer {
 public:
  // Precomputes the virtual pinhole and the resampling table for `camera`.
  // `gl` must outlive this object and hold the uploaded scene.
  ViewRenderer(GlRenderer* gl, const Camera& camera, const ViewRenderOptions& options);

  // False with `error` on GL failure or when the virtual view is too big.
  // near_z / far_z: clip planes (metres along the optical axis). depth may be
  // nullptr: then the triangle-id buffer is neither drawn nor read back.
  bool Render(const Rigid3d& cam_from_world, double near_z, double far_z, RgbImage* image,
              DepthMap* depth, std::string* error);

  const Camera& camera() const { return camera_; }
  // The pinhole actually rasterized (size and intrinsics; pose unset).
  const PinholeView& virtual_view() const { return virtual_; }
  bool distorted() const { return distorted_; }

 private:
  void BuildLookups();  // taps_ and depth_cells_ from the positions, which it then frees.

  GlRenderer* gl_;
  Camera camera_;
  ViewRenderOptions options_;
  PinholeView virtual_;
  bool distorted_ = false;
  // Virtual pixel position (COLMAP convention) of every output sample, s * s
  // per pixel in row-major sample order, and of every output pixel centre;
  // NaN where the ray falls outside the virtual view.
  std::vector<float> sample_x_, sample_y_, center_x_, center_y_;
  // Distorted cameras: the normalized ray (u, v, 1) of every pixel centre.
  std::vector<float> center_u_, center_v_;
  // The same positions as lookups into the virtual buffers, computed once:
  // each sample's bilinear taps, each pixel centre's triangle-id neighbourhood
  // (see ExactDepth). index kNone: outside the virtual view.
  struct BilinearTap {
    uint32_t index = 0;      // Top-left tap, y0 * width + x0.
    float fx = 0, fy = 0;    // Weights of the right and lower taps.
    uint16_t dx = 0, dy = 0; // 1 when the right / lower tap exists (else the border repeats).
  };
  struct DepthCell {
    uint32_t cell = 0;  // The virtual pixel containing the centre.
    uint32_t quad = 0;  // Top-left of the 2x2 pixels around it.
    uint16_t dx = 0, dy = 0;
  };
  std::vector<BilinearTap> taps_;
  std::vector<DepthCell> depth_cells_;
  RenderBuffers buffers_;
  std::vector<Eigen::Vector4d> planes_in_cam_;  // Per triangle, this frame's (n, d).
};

// Gaussian blur (sigma in pixels, 0: none) then additive Gaussian noise (sigma
// in grey levels, 0: none) from a generator seeded with `seed`, rounded and
// clamped to [0, 255]. Deterministic.
void ApplySensorEffects(double blur_sigma_px, double noise_sigma, uint64_t seed, RgbImage* image);

// PNG through OpenCV (RGB order converted), written atomically.
bool WritePng(const std::string& path, const RgbImage& image, std::string* error);
bool ReadPng(const std::string& path, RgbImage* image, std::string* error);

}  // namespace mvg::synth
