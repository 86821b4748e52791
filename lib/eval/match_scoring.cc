#include "lib/eval/match_scoring.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "lib/io/colmap_model.h"
#include "lib/util/thread_pool.h"

namespace mvg {
namespace {

// Inverse depth at pixel (col, row), 0 for none or outside.
double InverseDepthAt(const DepthMap& depth, int col, int row) {
  if (col < 0 || row < 0 || col >= depth.width || row >= depth.height) return 0;
  const double z = depth.At(col, row);
  return z > 0 ? 1 / z : 0;
}

// Neighbouring pixels whose depths differ by more than this (relative) are
// on different surfaces. Loose on purpose: a floor seen at a grazing angle
// changes depth by several percent from one pixel row to the next; the
// planarity tests below (second differences) are what reject creases.
constexpr double kSameSurfaceTolerance = 0.1;
// Second difference of inverse depth, relative to it, below which three
// pixels in a row lie on one plane (float32 depths give about 1e-7).
constexpr double kPlanarTolerance = 1e-4;

// Slope of inverse depth per pixel at `center` (inverse depth) from its
// neighbours `minus` and `plus`: central where the three lie on one plane,
// else one-sided toward the closer neighbour on the same surface, else 0.
double Slope(double minus, double center, double plus) {
  const auto same = [&](double other) {
    return other > 0 && std::abs(other - center) <= kSameSurfaceTolerance * center;
  };
  if (same(minus) && same(plus) && std::abs(minus - 2 * center + plus) <= kPlanarTolerance * center) {
    return 0.5 * (plus - minus);
  }
  // One-sided toward the closer neighbour: across a step or crease the other
  // one is the other surface.
  const bool use_plus = same(plus) && (!same(minus) || std::abs(plus - center) <= std::abs(center - minus));
  if (use_plus) return plus - center;
  if (same(minus)) return center - minus;
  return 0;
}

// Candidate depths of xy in `view`: the planar interpolation where it holds;
// else, for each surface pixel of the 2x2 around xy, its inverse depth
// extended to xy along that surface's slope (inverse depth is affine in the
// image on a plane) and its own depth, so a keypoint beside a crease or
// silhouette is tried on either side.
// Returns true for the planar interpolation (one hypothesis).
bool DepthHypotheses(const DepthMap& depth, const Eigen::Vector2d& xy, std::vector<double>* depths) {
  depths->clear();
  if (const std::optional<double> z = InterpolateDepth(depth, xy, kSameSurfaceTolerance)) {
    depths->push_back(*z);
    return true;
  }
  const int col0 = static_cast<int>(std::floor(xy.x() - 0.5)), row0 = static_cast<int>(std::floor(xy.y() - 0.5));
  for (int row = row0; row <= row0 + 1; ++row) {
    for (int col = col0; col <= col0 + 1; ++col) {
      const double inverse = InverseDepthAt(depth, col, row);
      if (!(inverse > 0)) continue;
      const double slope_x = Slope(InverseDepthAt(depth, col - 1, row), inverse, InverseDepthAt(depth, col + 1, row));
      const double slope_y = Slope(InverseDepthAt(depth, col, row - 1), inverse, InverseDepthAt(depth, col, row + 1));
      const double at_xy = inverse + slope_x * (xy.x() - (col + 0.5)) + slope_y * (xy.y() - (row + 0.5));
      if (at_xy > 0) depths->push_back(1 / at_xy);
      // The pixel's own depth too: on a curved surface (a sphere's rim) the
      // slope can carry it farther off than staying put.
      depths->push_back(1 / inverse);
    }
  }
  return false;
}

// Whether xy_from, lifted with `from`'s depth hypotheses, lands within
// max_error_px of xy_to in `to` and is visible there. *planar: the depth at
// xy_from was the planar interpolation; *empty: there was none.
bool Transfers(const ViewTruth& from, const ViewTruth& to, const Eigen::Vector2d& xy_from,
               const Eigen::Vector2d& xy_to, const MatchScoringOptions& options, bool* planar, bool* empty) {
  thread_local std::vector<double> depths, depths_in_to;
  *planar = DepthHypotheses(from.depth, xy_from, &depths);
  *empty = depths.empty();
  const Eigen::Vector3d ray = from.camera.CamFromImg(xy_from);
  if (!(ray.z() > 0)) return false;
  const Rigid3d world_from_cam = from.cam_from_world.Inverse();
  const double max_error_sq = options.max_error_px * options.max_error_px;
  for (const double z : depths) {
    const Eigen::Vector3d point_in_to = to.cam_from_world * (world_from_cam * (ray * (z / ray.z())));
    if (!(point_in_to.z() > 0)) continue;
    const std::optional<Eigen::Vector2d> xy = to.camera.ImgFromCam(point_in_to);
    if (!xy || (*xy - xy_to).squaredNorm() > max_error_sq) continue;
    // Not occluded: a surface seen around xy in `to` is at the point's depth.
    DepthHypotheses(to.depth, *xy, &depths_in_to);
    for (const double z_to : depths_in_to) {
      if (std::abs(z_to - point_in_to.z()) <= options.visibility_tolerance * point_in_to.z()) return true;
    }
  }
  return false;
}

}  // namespace

void MatchScoringOptions::Check() const {
  if (!(max_error_px > 0) || !std::isfinite(max_error_px)) {
    throw std::invalid_argument("MatchScoringOptions: max_error_px must be > 0, got " + std::to_string(max_error_px));
  }
  if (!(visibility_tolerance > 0 && visibility_tolerance < 1)) {
    throw std::invalid_argument("MatchScoringOptions: visibility_tolerance must be in (0, 1), got " +
                                std::to_string(visibility_tolerance));
  }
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
  bool planar = false, empty = false;
  const bool forward = Transfers(view1, view2, xy1, xy2, options, &planar, &empty);
  if (no_depth) *no_depth = empty;
  if (forward || planar || empty) return forward;
  // x1 sits where the depth is not planar (a silhouette of a round object):
  // the hypotheses may all miss the true surface; x2 then decides from its side.
  bool planar2 = false, empty2 = false;
  return Transfers(view2, view1, xy2, xy1, options, &planar2, &empty2) && planar2;
}

bool ScoreMatches(const FeatureMatches& features, const RigTruth& truth, const MatchScoringOptions& options,
                  int threads, MatchScore* score, std::string* error) {
  options.Check();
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
