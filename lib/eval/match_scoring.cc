#include "lib/eval/match_scoring.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "lib/io/colmap_model.h"
#include "lib/twoview/jobs.h"

namespace mvg {
namespace {

// Candidate depths of xy in `view`: the planar interpolation where it holds,
// else the distinct surfaces of the 2x2 pixels around xy.
void DepthHypotheses(const ViewTruth& view, const Eigen::Vector2d& xy, double tolerance, std::vector<double>* depths) {
  depths->clear();
  if (const std::optional<double> z = InterpolateDepth(view.depth, xy, tolerance)) {
    depths->push_back(*z);
    return;
  }
  const int col0 = static_cast<int>(std::floor(xy.x() - 0.5)), row0 = static_cast<int>(std::floor(xy.y() - 0.5));
  for (int row = row0; row <= row0 + 1; ++row) {
    for (int col = col0; col <= col0 + 1; ++col) {
      if (col < 0 || row < 0 || col >= view.depth.width || row >= view.depth.height) continue;
      const double z = view.depth.At(col, row);
      if (!(z > 0)) continue;
      const bool seen = std::any_of(depths->begin(), depths->end(),
                                    [&](double other) { return std::abs(other - z) <= tolerance * z; });
      if (!seen) depths->push_back(z);
    }
  }
}

}  // namespace

std::string MatchScoringOptions::Validate() const {
  if (!(max_error_px > 0) || !std::isfinite(max_error_px)) {
    return "max_error_px must be > 0, got " + std::to_string(max_error_px);
  }
  if (!(visibility_tolerance > 0 && visibility_tolerance < 1)) {
    return "visibility_tolerance must be in (0, 1), got " + std::to_string(visibility_tolerance);
  }
  return "";
}

double MatchScore::MedianCorrectPerPair() const {
  std::vector<size_t> correct;
  for (const PairMatchScore& pair : pairs) {
    if (pair.num_matches > 0) correct.push_back(pair.num_correct);
  }
  if (correct.empty()) return 0;
  std::sort(correct.begin(), correct.end());
  const size_t n = correct.size();
  return n % 2 ? static_cast<double>(correct[n / 2]) : 0.5 * static_cast<double>(correct[n / 2 - 1] + correct[n / 2]);
}

bool ReadRigTruth(const std::string& dir, const std::vector<std::string>& names, RigTruth* truth,
                  std::string* error) {
  RigTruth result;
  if (!ReadColmapModel(dir + "/gt", &result.model, error)) return false;
  for (const auto& [id, image] : result.model.images) result.image_by_name[image.name] = id;
  std::set<std::string> wanted(names.begin(), names.end());
  for (const auto& [id, image] : result.model.images) {
    if (!wanted.empty() && !wanted.count(image.name)) continue;
    ViewTruth view;
    view.camera = result.model.cameras.at(image.camera_id);
    view.cam_from_world = image.cam_from_world;
    const std::string path = dir + "/depth/" + image.name + ".depth";
    if (!ReadDepthMap(path, &view.depth, error)) return false;
    if (static_cast<uint64_t>(view.depth.width) != view.camera.width ||
        static_cast<uint64_t>(view.depth.height) != view.camera.height) {
      *error = path + ": depth map is " + std::to_string(view.depth.width) + "x" + std::to_string(view.depth.height) +
               " but camera " + std::to_string(image.camera_id) + " is " + std::to_string(view.camera.width) + "x" +
               std::to_string(view.camera.height);
      return false;
    }
    result.views[id] = std::move(view);
  }
  *truth = std::move(result);
  return true;
}

bool IsCorrectMatch(const ViewTruth& view1, const ViewTruth& view2, const Eigen::Vector2d& xy1,
                    const Eigen::Vector2d& xy2, const MatchScoringOptions& options, bool* no_depth) {
  thread_local std::vector<double> depths;
  DepthHypotheses(view1, xy1, options.visibility_tolerance, &depths);
  if (no_depth) *no_depth = depths.empty();
  const Eigen::Vector3d ray = view1.camera.CamFromImg(xy1);
  if (!(ray.z() > 0)) return false;
  const Rigid3d world_from_cam1 = view1.cam_from_world.Inverse();
  const double max_error_sq = options.max_error_px * options.max_error_px;
  for (const double z : depths) {
    const Eigen::Vector3d point_in_world = world_from_cam1 * (ray * (z / ray.z()));
    Eigen::Vector2d xy_in_2;
    if (!PointVisible(view2, point_in_world, options.visibility_tolerance, &xy_in_2)) continue;
    if ((xy_in_2 - xy2).squaredNorm() <= max_error_sq) return true;
  }
  return false;
}

bool ScoreMatches(const FeatureMatches& features, const RigTruth& truth, const MatchScoringOptions& options,
                  int threads, MatchScore* score, std::string* error) {
  if (const std::string problem = options.Validate(); !problem.empty()) {
    *error = problem;
    return false;
  }
  // The truth of each image of the file, by name.
  std::map<image_t, const ViewTruth*> view_of;
  for (const auto& [id, image] : features.images) {
    const auto by_name = truth.image_by_name.find(image.name);
    if (by_name == truth.image_by_name.end()) continue;
    const auto view = truth.views.find(by_name->second);
    if (view != truth.views.end()) view_of[id] = &view->second;
  }
  MatchScore result;
  result.pairs.resize(features.pairs.size());
  for (size_t p = 0; p < features.pairs.size(); ++p) {
    const ImagePairMatches& pair = features.pairs[p];
    for (const image_t id : {pair.image_id1, pair.image_id2}) {
      const auto image = features.images.find(id);
      if (image == features.images.end()) {
        *error = "pair (" + std::to_string(pair.image_id1) + ", " + std::to_string(pair.image_id2) +
                 ") names unknown image " + std::to_string(id);
        return false;
      }
      if (!view_of.count(id)) {
        *error = "image " + std::to_string(id) + " '" + image->second.name +
                 "' has no ground truth (no gt image of that name, or its depth map was not read)";
        return false;
      }
    }
    PairMatchScore& out = result.pairs[p];
    out.image_id1 = pair.image_id1;
    out.image_id2 = pair.image_id2;
    out.name1 = features.images.at(pair.image_id1).name;
    out.name2 = features.images.at(pair.image_id2).name;
    out.num_matches = pair.matches.size();
  }
  ParallelFor(features.pairs.size(), threads, [&](size_t p) {
    const ImagePairMatches& pair = features.pairs[p];
    const ImageKeypoints& image1 = features.images.at(pair.image_id1);
    const ImageKeypoints& image2 = features.images.at(pair.image_id2);
    const ViewTruth& view1 = *view_of.at(pair.image_id1);
    const ViewTruth& view2 = *view_of.at(pair.image_id2);
    PairMatchScore& out = result.pairs[p];
    for (const FeatureMatch& match : pair.matches) {
      bool no_depth = false;
      if (IsCorrectMatch(view1, view2, image1.keypoints.at(match.point2D_idx1).xy,
                         image2.keypoints.at(match.point2D_idx2).xy, options, &no_depth)) {
        ++out.num_correct;
      }
      if (no_depth) ++out.num_no_depth;
    }
  });
  for (const PairMatchScore& pair : result.pairs) {
    result.num_matches += pair.num_matches;
    result.num_correct += pair.num_correct;
    result.num_no_depth += pair.num_no_depth;
  }
  *score = std::move(result);
  return true;
}

FeatureMatches TrueTrackMatches(const Reconstruction& truth) {
  FeatureMatches features;
  for (const auto& [id, image] : truth.images) {
    ImageKeypoints& keypoints = features.images[id];
    keypoints.image_id = id;
    keypoints.camera_id = image.camera_id;
    keypoints.name = image.name;
    for (const Point2D& point : image.points2D) keypoints.keypoints.push_back({point.xy, 0, 0});
  }
  // Matches of (image1 < image2) from every point's track, pairs in id order.
  std::map<std::pair<image_t, image_t>, std::vector<FeatureMatch>> pairs;
  for (const auto& [point_id, point] : truth.points3D) {
    for (size_t a = 0; a < point.track.size(); ++a) {
      for (size_t b = 0; b < point.track.size(); ++b) {
        const TrackElement& ea = point.track[a];
        const TrackElement& eb = point.track[b];
        if (ea.image_id >= eb.image_id) continue;
        pairs[{ea.image_id, eb.image_id}].push_back({ea.point2D_idx, eb.point2D_idx});
      }
    }
  }
  for (auto& [ids, matches] : pairs) features.pairs.push_back({ids.first, ids.second, std::move(matches)});
  return features;
}

}  // namespace mvg
