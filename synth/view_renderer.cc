#include "synth/view_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lib/io/png.h"
#include "lib/util/thread_pool.h"
#include "synth/procedural.h"

namespace mvg::synth {
namespace {

// Runs fn(begin, end) on contiguous row ranges, one per thread, through
// lib/util's ParallelFor; every row is computed the same way whatever the
// split, so results do not depend on `threads`.
template <typename F>
void ParallelRows(int rows, int threads, F&& fn) {
  const int chunks = std::max(1, std::min(ResolveNumThreads(threads), rows));
  ParallelFor(static_cast<size_t>(chunks), chunks, [&](size_t chunk) {
    const int c = static_cast<int>(chunk);
    fn(static_cast<int>(int64_t(rows) * c / chunks), static_cast<int>(int64_t(rows) * (c + 1) / chunks));
  });
}

bool CameraHasDistortion(const Camera& camera) {
  const int first = camera.NumFocalParams() + 2;
  for (size_t k = first; k < camera.params.size(); ++k) {
    if (camera.params[k] != 0.0) return true;
  }
  return false;
}

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

// Where ExactDepth looks for the virtual position (vx, vy) (COLMAP
// convention, >= 0 inside the view): the containing pixel and the 2x2 pixels
// whose centres surround it.
template <typename Cell>
Cell DepthCellAt(int w, int h, float vx, float vy) {
  Cell cell;
  // vx, vy >= 0 here, so truncation is floor; the +1 shift keeps it so at -0.5.
  const int col = std::min(static_cast<int>(vx), w - 1), row = std::min(static_cast<int>(vy), h - 1);
  const int c0 = std::clamp(static_cast<int>(vx + 0.5f) - 1, 0, w - 1);
  const int r0 = std::clamp(static_cast<int>(vy + 0.5f) - 1, 0, h - 1);
  cell.cell = static_cast<uint32_t>(row * w + col);
  cell.quad = static_cast<uint32_t>(r0 * w + c0);
  cell.dx = c0 + 1 <= w - 1;
  cell.dy = r0 + 1 <= h - 1;
  return cell;
}

// The bilinear taps of SampleBilinear at (x, y).
template <typename Tap>
Tap TapAt(int w, int h, float x, float y) {
  Tap tap;
  const float ax = std::clamp(x - 0.5f, 0.f, static_cast<float>(w - 1));
  const float ay = std::clamp(y - 0.5f, 0.f, static_cast<float>(h - 1));
  const int x0 = std::min(static_cast<int>(ax), w - 1);
  const int y0 = std::min(static_cast<int>(ay), h - 1);
  tap.index = static_cast<uint32_t>(y0 * w + x0);
  tap.fx = ax - x0;
  tap.fy = ay - y0;
  tap.dx = x0 + 1 <= w - 1;
  tap.dy = y0 + 1 <= h - 1;
  return tap;
}

// The camera-frame z at which the ray through an output pixel centre meets
// the scene, computed in double from the triangle the rasterizer saw around
// the ray's virtual position (vx, vy): the triangle of the containing virtual
// pixel when its 2x2 neighbourhood is one triangle, else the first triangle
// of the neighbourhood that the ray actually passes through. So the depth is
// exact (a point on the mesh) for every camera model; 0 where nothing is hit.
// planes_in_cam[k] = (n, d) with n . X_cam = d for triangle k (this frame);
// candidates: the ids of the containing pixel, then of the 2x2 pixels around
// (vx, vy) (DepthCellAt).
inline float ExactDepth(const std::vector<WorldTriangle>& triangles,
                        const std::vector<Eigen::Vector4d>& planes_in_cam, const uint32_t candidates[5],
                        const Eigen::Vector3d& ray_in_cam, const Eigen::Matrix3d& world_from_cam,
                        const Eigen::Vector3d& center_in_world) {
  const bool uniform = candidates[0] == candidates[1] && candidates[0] == candidates[2] &&
                       candidates[0] == candidates[3] && candidates[0] == candidates[4];
  if (uniform) {
    // The common case, inside one triangle: its camera-frame plane alone.
    const uint32_t id = candidates[0];
    if (id == 0 || id > planes_in_cam.size()) return 0.f;
    const Eigen::Vector4d& plane = planes_in_cam[id - 1];
    const double denominator = plane.head<3>().dot(ray_in_cam);
    if (denominator == 0) return 0.f;
    const double s = plane.w() / denominator;
    return s > 0 ? static_cast<float>(s * ray_in_cam.z()) : 0.f;
  }
  // Around grid edges the neighbours are often coplanar triangles (a quad's
  // two halves, the cells of the ground): the ray meets their common plane.
  // Planes are unit-normal, so equal planes have equal coefficients.
  if (candidates[0] != 0 && candidates[0] <= planes_in_cam.size()) {
    const Eigen::Vector4d& plane = planes_in_cam[candidates[0] - 1];
    bool coplanar = true;
    for (int k = 1; k < 5 && coplanar; ++k) {
      const uint32_t id = candidates[k];
      coplanar = id != 0 && id <= planes_in_cam.size() &&
                 (id == candidates[0] || (planes_in_cam[id - 1] - plane).cwiseAbs().maxCoeff() <=
                                             1e-9 * std::max(1.0, std::abs(plane.w())));
    }
    if (coplanar) {
      const double denominator = plane.head<3>().dot(ray_in_cam);
      if (denominator != 0) {
        const double s = plane.w() / denominator;
        if (s > 0) return static_cast<float>(s * ray_in_cam.z());
      }
    }
  }
  const Eigen::Vector3d ray_in_world = world_from_cam * ray_in_cam;
  const auto intersect = [&](uint32_t id, bool need_inside, double* z) {
    if (id == 0 || id > triangles.size()) return false;
    const WorldTriangle& t = triangles[id - 1];
    const double denominator = t.normal.dot(ray_in_world);
    if (denominator == 0) return false;
    const double s = (t.d - t.normal.dot(center_in_world)) / denominator;
    if (!(s > 0)) return false;
    if (need_inside) {
      const Eigen::Vector3d p = center_in_world + s * ray_in_world;
      const double eps = -1e-7 * t.normal.squaredNorm();
      if (t.normal.dot((t.b - p).cross(t.c - p)) < eps || t.normal.dot((t.c - p).cross(t.a - p)) < eps ||
          t.normal.dot((t.a - p).cross(t.b - p)) < eps) {
        return false;
      }
    }
    *z = s * ray_in_cam.z();
    return true;
  };
  double z = 0;
  for (int k = 0; k < 5; ++k) {
    bool tried = false;  // The same triangle around several corners: test it once.
    for (int j = 0; j < k && !tried; ++j) tried = candidates[j] == candidates[k];
    if (!tried && intersect(candidates[k], true, &z)) return static_cast<float>(z);
  }
  return intersect(candidates[0], false, &z) ? static_cast<float>(z) : 0.f;
}

}  // namespace

ViewRenderer::ViewRenderer(GlRenderer* gl, const Camera& camera, const ViewRenderOptions& options)
    : gl_(gl), camera_(camera), options_(options) {
  const int s = std::max(1, options_.supersample);
  options_.supersample = s;
  const int width = static_cast<int>(camera.width), height = static_cast<int>(camera.height);
  distorted_ = CameraHasDistortion(camera) || camera.model_id == CameraModelId::kOpenCVFisheye;
  if (!distorted_) {
    virtual_.width = width * s;
    virtual_.height = height * s;
    virtual_.fx = camera.FocalLengthX() * s;
    virtual_.fy = camera.FocalLengthY() * s;
    virtual_.cx = camera.PrincipalPointX() * s;
    virtual_.cy = camera.PrincipalPointY() * s;
    center_x_.resize(static_cast<size_t>(width) * height);
    center_y_.resize(center_x_.size());
    for (int row = 0; row < height; ++row) {
      for (int col = 0; col < width; ++col) {
        center_x_[static_cast<size_t>(row) * width + col] = static_cast<float>((col + 0.5) * s);
        center_y_[static_cast<size_t>(row) * width + col] = static_cast<float>((row + 0.5) * s);
      }
    }
    BuildLookups();
    return;
  }
  // Normalized coordinates (u / w, v / w) of every sample and pixel centre.
  const double max_tan = std::tan(options_.max_half_fov_deg * M_PI / 180);
  const size_t num_pixels = static_cast<size_t>(width) * height;
  sample_x_.assign(num_pixels * s * s, kNaN);
  sample_y_.assign(num_pixels * s * s, kNaN);
  center_x_.assign(num_pixels, kNaN);
  center_y_.assign(num_pixels, kNaN);
  const auto normalized = [&](double x, double y, float* u, float* v) {
    const Eigen::Vector3d ray = camera.CamFromImg(Eigen::Vector2d(x, y));
    if (!(ray.z() > 0) || !ray.allFinite()) return;
    const double nu = ray.x() / ray.z(), nv = ray.y() / ray.z();
    if (std::abs(nu) > max_tan || std::abs(nv) > max_tan) return;
    *u = static_cast<float>(nu);
    *v = static_cast<float>(nv);
  };
  ParallelRows(height, options_.threads, [&](int begin, int end) {
    for (int row = begin; row < end; ++row) {
      for (int col = 0; col < width; ++col) {
        const size_t p = static_cast<size_t>(row) * width + col;
        normalized(col + 0.5, row + 0.5, &center_x_[p], &center_y_[p]);
        if (s == 1) {
          sample_x_[p] = center_x_[p];
          sample_y_[p] = center_y_[p];
          continue;
        }
        for (int b = 0; b < s; ++b) {
          for (int a = 0; a < s; ++a) {
            const size_t k = p * s * s + b * s + a;
            normalized(col + (a + 0.5) / s, row + (b + 0.5) / s, &sample_x_[k], &sample_y_[k]);
          }
        }
      }
    }
  });
  // Bounds of all rays, and the finest sampling of the normalized plane
  // between neighbouring output pixels, which sets the virtual focal lengths.
  double umin = 1e30, umax = -1e30, vmin = 1e30, vmax = -1e30, max_density = 0;
  for (size_t k = 0; k < sample_x_.size(); ++k) {
    if (std::isnan(sample_x_[k])) continue;
    umin = std::min<double>(umin, sample_x_[k]);
    umax = std::max<double>(umax, sample_x_[k]);
    vmin = std::min<double>(vmin, sample_y_[k]);
    vmax = std::max<double>(vmax, sample_y_[k]);
  }
  for (int row = 0; row + 1 < height; ++row) {
    for (int col = 0; col + 1 < width; ++col) {
      const size_t p = static_cast<size_t>(row) * width + col;
      if (std::isnan(center_x_[p]) || std::isnan(center_x_[p + 1]) || std::isnan(center_x_[p + width])) continue;
      const double dx = std::hypot(center_x_[p + 1] - center_x_[p], center_y_[p + 1] - center_y_[p]);
      const double dy = std::hypot(center_x_[p + width] - center_x_[p], center_y_[p + width] - center_y_[p]);
      if (dx > 0) max_density = std::max(max_density, 1 / dx);
      if (dy > 0) max_density = std::max(max_density, 1 / dy);
    }
  }
  if (!(umax > umin) || !(vmax > vmin) || !(max_density > 0)) {
    // Nothing projects: keep a tiny valid view; every pixel is background.
    umin = vmin = -1;
    umax = vmax = 1;
    max_density = 1;
  }
  const int max_size = std::min(8192, gl_->MaxRenderSize());
  constexpr int kMargin = 2;
  double f = s * max_density;
  const double limit = std::min((max_size - 2 * kMargin - 1) / (umax - umin),
                                (max_size - 2 * kMargin - 1) / (vmax - vmin));
  f = std::min(f, limit);  // Coarser than asked only when the GL limit forces it.
  virtual_.fx = virtual_.fy = f;
  virtual_.cx = kMargin - umin * f;
  virtual_.cy = kMargin - vmin * f;
  virtual_.width = static_cast<int>(std::ceil((umax - umin) * f)) + 2 * kMargin;
  virtual_.height = static_cast<int>(std::ceil((vmax - vmin) * f)) + 2 * kMargin;
  const auto to_virtual = [&](std::vector<float>& xs, std::vector<float>& ys) {
    for (size_t k = 0; k < xs.size(); ++k) {
      if (std::isnan(xs[k])) continue;
      xs[k] = static_cast<float>(f * xs[k] + virtual_.cx);
      ys[k] = static_cast<float>(f * ys[k] + virtual_.cy);
    }
  };
  center_u_ = center_x_;
  center_v_ = center_y_;
  to_virtual(sample_x_, sample_y_);
  to_virtual(center_x_, center_y_);
  BuildLookups();
}

void ViewRenderer::BuildLookups() {
  const int w = virtual_.width, h = virtual_.height;
  // NaN: the ray falls outside the virtual view.
  taps_.resize(sample_x_.size());
  for (size_t k = 0; k < sample_x_.size(); ++k) {
    if (std::isnan(sample_x_[k])) {
      taps_[k].index = kNone;
    } else {
      taps_[k] = TapAt<BilinearTap>(w, h, sample_x_[k], sample_y_[k]);
    }
  }
  depth_cells_.resize(center_x_.size());
  for (size_t k = 0; k < center_x_.size(); ++k) {
    if (std::isnan(center_x_[k])) {
      depth_cells_[k].cell = kNone;
    } else {
      depth_cells_[k] = DepthCellAt<DepthCell>(w, h, center_x_[k], center_y_[k]);
    }
  }
  // The positions themselves are not needed any more.
  for (std::vector<float>* v : {&sample_x_, &sample_y_, &center_x_, &center_y_}) std::vector<float>().swap(*v);
}

bool ViewRenderer::Render(const Rigid3d& cam_from_world, double near_z, double far_z,
                          RgbImage* image, DepthMap* depth, std::string* error) {
  PinholeView view = virtual_;
  view.cam_from_world = cam_from_world;
  view.near_z = near_z;
  view.far_z = far_z;
  RenderSettings settings = options_.settings;
  settings.triangle_ids = depth != nullptr;
  if (!gl_->Render(view, settings, &buffers_, error)) return false;
  const int width = static_cast<int>(camera_.width), height = static_cast<int>(camera_.height);
  const int s = options_.supersample;
  image->width = width;
  image->height = height;
  image->rgb.resize(static_cast<size_t>(width) * height * 3);
  if (depth) {
    depth->width = width;
    depth->height = height;
    depth->z.resize(static_cast<size_t>(width) * height);
  }
  const std::vector<WorldTriangle>& triangles = gl_->Triangles();
  const Eigen::Matrix3d world_from_cam = cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d center_in_world = cam_from_world.OriginOfBInA();
  const double fx = camera_.FocalLengthX(), fy = camera_.FocalLengthY();
  const double cx = camera_.PrincipalPointX(), cy = camera_.PrincipalPointY();
  const double inv_fx = 1 / fx, inv_fy = 1 / fy;
  // Every triangle's plane in this camera: n_cam = R n_world,
  // d_cam = d_world + n_cam . t, so that n_cam . X_cam = d_cam.
  const Eigen::Matrix3d cam_from_world_rotation = cam_from_world.rotation.toRotationMatrix();
  planes_in_cam_.resize(depth ? triangles.size() : 0);
  ParallelRows(static_cast<int>(planes_in_cam_.size()), options_.threads, [&](int begin, int end) {
    for (int k = begin; k < end; ++k) {
      // Unit normal (ExactDepth compares planes); degenerate triangles keep 0.
      const double norm = triangles[k].normal.norm();
      const double scale = norm > 0 ? 1 / norm : 0;
      const Eigen::Vector3d n = cam_from_world_rotation * (scale * triangles[k].normal);
      planes_in_cam_[k] << n, scale * triangles[k].d + n.dot(cam_from_world.translation);
    }
  });
  // Raw pointers in locals: the byte stores below may alias anything else,
  // members and vector internals included, which would be reloaded after each.
  const bool distorted = distorted_;
  const float* center_u = center_u_.data();
  const float* center_v = center_v_.data();
  const DepthCell* depth_cells = depth_cells_.data();
  const uint32_t* ids = buffers_.triangle.data();
  const uint32_t virtual_width = static_cast<uint32_t>(buffers_.width);
  const auto pixel_depth = [&](int col, int row, size_t p) {
    const Eigen::Vector3d ray = distorted ? Eigen::Vector3d(center_u[p], center_v[p], 1.0)
                                          : Eigen::Vector3d((col + 0.5 - cx) * inv_fx, (row + 0.5 - cy) * inv_fy, 1.0);
    const DepthCell& cell = depth_cells[p];
    if (cell.cell == kNone) return 0.f;
    const uint32_t below = cell.dy * virtual_width;
    const uint32_t candidates[5] = {ids[cell.cell], ids[cell.quad], ids[cell.quad + cell.dx], ids[cell.quad + below],
                                    ids[cell.quad + cell.dx + below]};
    return ExactDepth(triangles, planes_in_cam_, candidates, ray, world_from_cam, center_in_world);
  };
  if (!distorted_ && s == 1) {
    // The rasterized view is the image; hand its buffer over (the next frame
    // resizes the other one).
    image->rgb.swap(buffers_.rgb);
    if (!depth) return true;
    // Each pixel centre is a rasterizer sample, so the triangle GL drew there
    // is the one its ray meets: its plane alone gives the depth (the 2x2 search
    // of ExactDepth is for rays between virtual pixel centres).
    ParallelRows(height, options_.threads, [&](int begin, int end) {
      for (int row = begin; row < end; ++row) {
        const double v = (row + 0.5 - cy) * inv_fy;
        const uint32_t* ids = &buffers_.triangle[static_cast<size_t>(row) * width];
        float* out = &depth->z[static_cast<size_t>(row) * width];
        for (int col = 0; col < width; ++col) {
          const uint32_t id = ids[col];
          float z = 0.f;
          if (id != 0 && id <= planes_in_cam_.size()) {
            const Eigen::Vector4d& plane = planes_in_cam_[id - 1];
            const double denominator = plane.x() * ((col + 0.5 - cx) * inv_fx) + plane.y() * v + plane.z();
            if (denominator != 0) {
              const double s_ray = plane.w() / denominator;
              if (s_ray > 0) z = static_cast<float>(s_ray);
            }
          }
          out[col] = z;
        }
      }
    });
    return true;
  }
  const Eigen::Vector3f background = gl_->Background() * 255.f;
  const float inv_count = 1.f / (s * s);
  const uint8_t* virtual_rgb = buffers_.rgb.data();
  const BilinearTap* taps = taps_.data();
  uint8_t* out_rgb = image->rgb.data();
  float* out_z = depth ? depth->z.data() : nullptr;
  ParallelRows(height, options_.threads, [&](int begin, int end) {
    for (int row = begin; row < end; ++row) {
      for (int col = 0; col < width; ++col) {
        const size_t p = static_cast<size_t>(row) * width + col;
        float sum[3] = {0, 0, 0};
        if (!distorted) {
          for (int b = 0; b < s; ++b) {
            const uint8_t* src = &virtual_rgb[((static_cast<size_t>(row) * s + b) * virtual_width + col * s) * 3];
            for (int a = 0; a < s; ++a) {
              for (int c = 0; c < 3; ++c) sum[c] += src[a * 3 + c];
            }
          }
        } else {
          const size_t row_bytes = static_cast<size_t>(virtual_width) * 3;
          for (int k = 0; k < s * s; ++k) {
            const BilinearTap& tap = taps[p * s * s + k];
            if (tap.index == kNone) {
              for (int c = 0; c < 3; ++c) sum[c] += background[c];
              continue;
            }
            const uint8_t* p00 = &virtual_rgb[static_cast<size_t>(tap.index) * 3];
            const uint8_t* p10 = p00 + 3 * tap.dx;
            const uint8_t* p01 = p00 + row_bytes * tap.dy;
            const uint8_t* p11 = p01 + 3 * tap.dx;
            const float fx = tap.fx, fy = tap.fy;
            for (int c = 0; c < 3; ++c) {
              sum[c] += (1 - fx) * (1 - fy) * p00[c] + fx * (1 - fy) * p10[c] + (1 - fx) * fy * p01[c] + fx * fy * p11[c];
            }
          }
        }
        for (int c = 0; c < 3; ++c) {
          out_rgb[p * 3 + c] = static_cast<uint8_t>(std::clamp(sum[c] * inv_count + 0.5f, 0.f, 255.f));
        }
        if (out_z) out_z[p] = pixel_depth(col, row, p);
      }
    }
  });
  return true;
}

void ApplySensorEffects(double blur_sigma_px, double noise_sigma, uint64_t seed, RgbImage* image) {
  cv::Mat mat(image->height, image->width, CV_8UC3, image->rgb.data());
  if (blur_sigma_px > 0) {
    cv::Mat blurred;
    cv::GaussianBlur(mat, blurred, cv::Size(0, 0), blur_sigma_px, blur_sigma_px, cv::BORDER_REFLECT);
    blurred.copyTo(mat);
  }
  if (noise_sigma > 0) {
    SceneRng rng(seed);
    for (size_t k = 0; k < image->rgb.size(); k += 2) {
      // Box-Muller: two normal draws per two uniforms.
      const double u1 = std::max(rng.Uniform(), 1e-300), u2 = rng.Uniform();
      const double r = std::sqrt(-2 * std::log(u1));
      const double n[2] = {r * std::cos(2 * M_PI * u2), r * std::sin(2 * M_PI * u2)};
      for (int j = 0; j < 2 && k + j < image->rgb.size(); ++j) {
        const double v = image->rgb[k + j] + noise_sigma * n[j];
        image->rgb[k + j] = static_cast<uint8_t>(std::clamp(std::lround(v), 0l, 255l));
      }
    }
  }
}

bool WritePng(const std::string& path, const RgbImage& image, std::string* error) {
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return WritePngAtomic(path, bgr, error, {cv::IMWRITE_PNG_COMPRESSION, 3});
}

bool ReadPng(const std::string& path, RgbImage* image, std::string* error) {
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) {
    *error = "cannot read image " + path;
    return false;
  }
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  image->width = rgb.cols;
  image->height = rgb.rows;
  image->rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
  return true;
}

}  // namespace mvg::synth
