#include "synth/dataset.h"

#include <dirent.h>
#include <sys/stat.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <set>

#include "lib/io/colmap_model.h"
#include "lib/util/atomic_file.h"

namespace mvg::synth {
namespace {

bool MakeDir(const std::string& path, std::string* error) {
  if (mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    *error = "cannot create folder " + path + ": " + std::strerror(errno);
    return false;
  }
  return true;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string DepthName(const std::string& image_name) { return image_name + ".depth"; }

std::vector<std::string> FilesIn(const std::string& dir) {
  std::vector<std::string> names;
  if (DIR* d = opendir(dir.c_str())) {
    while (const dirent* entry = readdir(d)) {
      const std::string name = entry->d_name;
      if (name != "." && name != "..") names.push_back(name);
    }
    closedir(d);
  }
  return names;
}

// An earlier dataset's files that this one does not write (images and depth
// maps of views it lacks, a corners.txt without a board, binary gt files):
// removed when the outputs are committed, so no reader mixes them with the
// new truth.
void RemoveStaleOutputs(const std::string& out_dir, const std::vector<ViewSpec>& views, bool has_corners) {
  std::set<std::string> images, depths;
  for (const ViewSpec& view : views) {
    images.insert(view.name);
    depths.insert(DepthName(view.name));
  }
  for (const std::string& name : FilesIn(out_dir + "/images")) {
    if (!images.count(name)) RemoveOutputOnCommit(out_dir + "/images/" + name);
  }
  for (const std::string& name : FilesIn(out_dir + "/depth")) {
    if (!depths.count(name)) RemoveOutputOnCommit(out_dir + "/depth/" + name);
  }
  for (const char* name : {"cameras.bin", "images.bin", "points3D.bin"}) {
    RemoveOutputOnCommit(out_dir + "/gt/" + name);
  }
  if (!has_corners) RemoveOutputOnCommit(out_dir + "/corners.txt");
}

}  // namespace

void ClipPlanes(const Eigen::AlignedBox3d& bounds, const Rigid3d& cam_from_world, double* near_z,
                double* far_z) {
  double zmax = 0;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d corner = bounds.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k));
    zmax = std::max(zmax, (cam_from_world * corner).z());
  }
  *far_z = std::max(zmax * 1.01, 1e-3);
  *near_z = *far_z * 1e-5;
}

bool RenderDataset(const Scene& scene, const std::map<camera_t, Camera>& cameras,
                   const std::vector<ViewSpec>& views, const DatasetOptions& options,
                   const std::string& out_dir, DatasetSummary* summary, std::string* error) {
  *summary = DatasetSummary();
  const std::string problem = scene.Validate();
  if (!problem.empty()) {
    *error = problem;
    return false;
  }
  if (views.empty()) {
    *error = "no views to render";
    return false;
  }
  for (const auto& [id, camera] : cameras) {
    const std::string camera_problem = camera.Validate();
    if (!camera_problem.empty()) {
      *error = "camera " + std::to_string(id) + ": " + camera_problem;
      return false;
    }
  }
  for (const char* sub : {"", "/images", "/depth", "/gt"}) {
    if (!MakeDir(out_dir + std::string(sub), error)) return false;
  }
  RemoveStaleOutputs(out_dir, views, scene.target.has_value());
  std::unique_ptr<GlRenderer> gl = GlRenderer::Create(options.raster_threads, error);
  if (!gl) return false;
  if (!gl->Upload(scene, error)) return false;
  summary->renderer = gl->RendererName();

  TrackOptions track_options = options.tracks;
  track_options.seed = options.seed;
  Reconstruction truth;
  for (const auto& [id, camera] : cameras) truth.cameras[id] = camera;
  std::map<camera_t, std::unique_ptr<ViewRenderer>> renderers;
  std::vector<SurfaceSample> samples;
  std::vector<size_t> first_sample_of_view;
  CornerTruth corner_truth;
  if (scene.target) corner_truth.target = *scene.target;
  const Eigen::AlignedBox3d bounds = scene.Bounds();

  // Pass 1: render, write, draw the candidate surface points.
  for (size_t v = 0; v < views.size(); ++v) {
    const ViewSpec& spec = views[v];
    const auto camera_it = cameras.find(spec.camera_id);
    if (camera_it == cameras.end()) {
      *error = "view " + spec.name + " refers to unknown camera " + std::to_string(spec.camera_id);
      return false;
    }
    auto& renderer = renderers[spec.camera_id];
    if (!renderer) {
      renderer = std::make_unique<ViewRenderer>(gl.get(), camera_it->second, options.render);
      summary->virtual_views[spec.camera_id] = renderer->virtual_view();
    }
    auto start = std::chrono::steady_clock::now();
    double near_z, far_z;
    ClipPlanes(bounds, spec.cam_from_world, &near_z, &far_z);
    RgbImage image;
    ViewTruth view;
    view.camera = camera_it->second;
    view.cam_from_world = spec.cam_from_world;
    if (!renderer->Render(spec.cam_from_world, near_z, far_z, &image, &view.depth, error)) return false;
    summary->render_s += SecondsSince(start);
    bool sees_something = false;
    for (float z : view.depth.z) {
      if (z > 0) {
        sees_something = true;
        break;
      }
    }
    if (!sees_something) {
      const Eigen::Vector3d c = spec.cam_from_world.OriginOfBInA();
      *error = "view " + spec.name + " (camera centre " + std::to_string(c.x()) + " " + std::to_string(c.y()) +
               " " + std::to_string(c.z()) + ") sees nothing of the scene";
      return false;
    }
    start = std::chrono::steady_clock::now();
    first_sample_of_view.push_back(samples.size());
    std::vector<SurfaceSample> view_samples = SampleVisibleSurface(view, image.rgb, v, track_options);
    samples.insert(samples.end(), view_samples.begin(), view_samples.end());
    if (scene.target) {
      CornerView corners = ProjectCorners(*scene.target, view.camera, spec.cam_from_world);
      corners.image_id = static_cast<image_t>(v + 1);
      corners.name = spec.name;
      corner_truth.views.push_back(std::move(corners));
    }
    summary->truth_s += SecondsSince(start);
    start = std::chrono::steady_clock::now();
    if (options.blur_sigma_px > 0 || options.noise_sigma > 0) {
      ApplySensorEffects(options.blur_sigma_px, options.noise_sigma,
                         options.seed * 0x2545f4914f6cdd1dull + v + 1, &image);
    }
    if (!WritePng(out_dir + "/images/" + spec.name, image, error)) return false;
    if (!WriteDepthMap(out_dir + "/depth/" + DepthName(spec.name), view.depth, error)) return false;
    summary->write_s += SecondsSince(start);

    Image gt_image;
    gt_image.image_id = static_cast<image_t>(v + 1);
    gt_image.name = spec.name;
    gt_image.camera_id = spec.camera_id;
    gt_image.cam_from_world = spec.cam_from_world;
    truth.images[gt_image.image_id] = gt_image;
    if (options.progress) options.progress(v + 1, views.size());
  }

  // Pass 2: every candidate against every view's depth (read back from disk,
  // so memory stays at one depth map).
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::vector<std::pair<image_t, Eigen::Vector2d>>> observations(samples.size());
  for (size_t v = 0; v < views.size(); ++v) {
    ViewTruth view;
    view.camera = cameras.at(views[v].camera_id);
    view.cam_from_world = views[v].cam_from_world;
    // Staged, not yet renamed into place, when a tool's OutputTransaction is open.
    if (!ReadDepthMap(PathToRead(out_dir + "/depth/" + DepthName(views[v].name)), &view.depth, error)) return false;
    ObserveSamples(view, static_cast<image_t>(v + 1), samples, track_options, &observations);
  }
  AddTracks(samples, observations, track_options, &truth);
  if (!WriteColmapModel(truth, out_dir + "/gt", ModelFormat::kText, error, options.comment)) return false;
  if (scene.target) {
    if (!WriteCornerTruth(out_dir + "/corners.txt", corner_truth, options.comment, error)) return false;
    summary->num_corner_views = corner_truth.views.size();
  }
  summary->truth_s += SecondsSince(start);
  summary->num_images = truth.images.size();
  summary->num_points3D = truth.points3D.size();
  summary->num_observations = truth.NumObservations();
  return true;
}

}  // namespace mvg::synth
