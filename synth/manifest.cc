#include "synth/manifest.h"

#include <nlohmann/json.hpp>

namespace mvg::synth {
namespace {

nlohmann::json PoseJson(const Rigid3d& b_from_a) {
  const Eigen::Quaterniond& q = b_from_a.rotation;
  return {{"qw", q.w()}, {"qx", q.x()}, {"qy", q.y()}, {"qz", q.z()},
          {"tx", b_from_a.translation.x()}, {"ty", b_from_a.translation.y()}, {"tz", b_from_a.translation.z()}};
}

}  // namespace

std::string ManifestJson(const ManifestRequest& request, const Scene& scene, const std::map<camera_t, Camera>& cameras,
                         const std::vector<ViewSpec>& views, const DatasetOptions& options,
                         const DatasetSummary& summary) {
  nlohmann::json manifest;
  manifest["tool"] = request.tool;
  manifest["version"] = request.version;
  manifest["command_line"] = request.command_line;
  manifest["seed"] = request.seed;
  const Eigen::AlignedBox3d bounds = scene.Bounds();
  manifest["scene"] = {{"source", request.scene_source}, {"name", scene.name}, {"triangles", scene.NumTriangles()},
                       {"vertices", scene.NumVertices()}, {"textures", scene.textures.size()},
                       {"bounds_min", {bounds.min().x(), bounds.min().y(), bounds.min().z()}},
                       {"bounds_max", {bounds.max().x(), bounds.max().y(), bounds.max().z()}},
                       {"up_in_world", {scene.up_in_world.x(), scene.up_in_world.y(), scene.up_in_world.z()}}};
  if (request.triangle_budget >= 0) manifest["scene"]["triangle_budget"] = request.triangle_budget;
  if (request.texture_size >= 0) manifest["scene"]["texture_size"] = request.texture_size;
  if (!scene.repetition.empty()) manifest["scene"]["repetition"] = scene.repetition;
  if (scene.target) {
    const BoardSpec& board = scene.target->board;
    manifest["scene"]["board"] = {{"cols", board.CornerCols()}, {"rows", board.CornerRows()},
                                  {"square", board.Square()},
                                  {"target_from_world", PoseJson(scene.target->target_from_world)}};
    if (board.IsCharuco()) {
      manifest["scene"]["board"]["squares_x"] = board.charuco.squares_x;
      manifest["scene"]["board"]["squares_y"] = board.charuco.squares_y;
      manifest["scene"]["board"]["marker"] = board.charuco.marker;
      manifest["scene"]["board"]["dictionary"] = board.charuco.dictionary_name;
    }
    if (board.NumFaces() > 1) {
      nlohmann::json faces = nlohmann::json::array();
      for (int f = 0; f < board.NumFaces(); ++f) faces.push_back(PoseJson(board.TargetFromFace(f)));
      manifest["scene"]["board"]["target_from_faces"] = faces;
    }
  }
  manifest["trajectory"] = {{"type", request.trajectory}, {"views", views.size()}};
  if (request.trajectory == "orbit") {
    manifest["trajectory"]["elevation_deg"] = request.elevation_deg;
    manifest["trajectory"]["radius"] = request.orbit_radius;
  }
  if (!request.poses_model.empty()) manifest["trajectory"]["poses"] = request.poses_model;
  nlohmann::json camera_list = nlohmann::json::array();
  for (const auto& [id, camera] : cameras) {
    const PinholeView& v = summary.virtual_views.at(id);
    camera_list.push_back({{"camera_id", id}, {"model", camera.ModelName()}, {"width", camera.width},
                           {"height", camera.height}, {"params", camera.params},
                           {"virtual_pinhole", {{"width", v.width}, {"height", v.height}, {"fx", v.fx},
                                                {"fy", v.fy}, {"cx", v.cx}, {"cy", v.cy}}}});
  }
  manifest["cameras"] = camera_list;
  manifest["render"] = {{"supersample", options.render.supersample}, {"lighting", options.render.settings.lighting},
                        {"noise_sigma", options.noise_sigma}, {"blur_sigma_px", options.blur_sigma_px},
                        {"max_half_fov_deg", options.render.max_half_fov_deg}, {"renderer", summary.renderer},
                        {"pixel_convention", "COLMAP: top-left image corner (0,0), first pixel centre (0.5,0.5)"}};
  manifest["ground_truth"] = {{"points_per_view", options.tracks.points_per_view},
                              {"visibility_tolerance", options.tracks.visibility_tolerance},
                              {"min_track_length", 2},
                              {"points3D", summary.num_points3D},
                              {"observations", summary.num_observations}};
  nlohmann::json images = nlohmann::json::array();
  for (size_t k = 0; k < views.size(); ++k) {
    images.push_back({{"image_id", k + 1}, {"name", views[k].name}, {"camera_id", views[k].camera_id},
                      {"image", "images/" + views[k].name}, {"depth", "depth/" + views[k].name + ".depth"},
                      {"cam_from_world", PoseJson(views[k].cam_from_world)}});
  }
  manifest["images"] = images;
  manifest["files"] = {{"images", "images/"}, {"depth", "depth/"}, {"gt", "gt/"}};
  if (scene.target) manifest["files"]["corners"] = "corners.txt";
  return manifest.dump(2) + "\n";
}

}  // namespace mvg::synth
