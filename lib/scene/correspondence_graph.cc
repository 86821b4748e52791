#include "lib/scene/correspondence_graph.h"

#include <algorithm>
#include <deque>
#include <set>
#include <stdexcept>
#include <string>

namespace mvg {
namespace {

bool ElementLess(const TrackElement& a, const TrackElement& b) {
  return a.image_id != b.image_id ? a.image_id < b.image_id : a.point2D_idx < b.point2D_idx;
}

// Where an observation of `image_id` is, or would go, in a list sorted by
// image id (at most one observation per image).
std::vector<TrackElement>::iterator FindImage(std::vector<TrackElement>* list, image_t image_id) {
  return std::lower_bound(list->begin(), list->end(), image_id,
                          [](const TrackElement& e, image_t id) { return e.image_id < id; });
}

}  // namespace

void CorrespondenceGraph::AddImage(image_t image_id, size_t num_points2D) {
  if (images_.count(image_id)) {
    throw std::invalid_argument("correspondence graph: image " + std::to_string(image_id) + " added twice");
  }
  images_[image_id].correspondences.resize(num_points2D);
}

const CorrespondenceGraph::ImageNode& CorrespondenceGraph::Node(image_t image_id) const {
  const auto it = images_.find(image_id);
  if (it == images_.end()) {
    throw std::invalid_argument("correspondence graph: unknown image " + std::to_string(image_id));
  }
  return it->second;
}

size_t CorrespondenceGraph::AddCorrespondences(image_t image_id1, image_t image_id2,
                                               const std::vector<FeatureMatch>& matches) {
  if (image_id1 == image_id2) {
    throw std::invalid_argument("correspondence graph: image " + std::to_string(image_id1) + " matched to itself");
  }
  Node(image_id1);
  Node(image_id2);
  ImageNode& node1 = images_[image_id1];
  ImageNode& node2 = images_[image_id2];
  size_t added = 0;
  for (const FeatureMatch& match : matches) {
    if (match.point2D_idx1 >= node1.correspondences.size() || match.point2D_idx2 >= node2.correspondences.size()) {
      throw std::invalid_argument("correspondence graph: match (" + std::to_string(match.point2D_idx1) + ", " +
                                  std::to_string(match.point2D_idx2) + ") of images " + std::to_string(image_id1) +
                                  ", " + std::to_string(image_id2) + " out of range");
    }
    auto& list1 = node1.correspondences[match.point2D_idx1];
    auto& list2 = node2.correspondences[match.point2D_idx2];
    const TrackElement to2{image_id2, match.point2D_idx2}, to1{image_id1, match.point2D_idx1};
    // Both directions or neither: check before inserting.
    const auto at1 = FindImage(&list1, image_id2), at2 = FindImage(&list2, image_id1);
    if ((at1 != list1.end() && at1->image_id == image_id2) || (at2 != list2.end() && at2->image_id == image_id1)) {
      continue;
    }
    if (list1.empty()) ++node1.num_observations;
    if (list2.empty()) ++node2.num_observations;
    list1.insert(at1, to2);
    list2.insert(at2, to1);
    ++node1.num_correspondences;
    ++node2.num_correspondences;
    ++added;
  }
  if (added > 0) pair_counts_[std::minmax(image_id1, image_id2)] += added;
  return added;
}

size_t CorrespondenceGraph::NumPoints2D(image_t image_id) const { return Node(image_id).correspondences.size(); }

size_t CorrespondenceGraph::NumObservationsForImage(image_t image_id) const {
  return Node(image_id).num_observations;
}

size_t CorrespondenceGraph::NumCorrespondencesForImage(image_t image_id) const {
  return Node(image_id).num_correspondences;
}

size_t CorrespondenceGraph::NumCorrespondencesBetweenImages(image_t image_id1, image_t image_id2) const {
  const auto it = pair_counts_.find(std::minmax(image_id1, image_id2));
  return it == pair_counts_.end() ? 0 : it->second;
}

const std::vector<TrackElement>& CorrespondenceGraph::FindCorrespondences(image_t image_id,
                                                                          point2D_t point2D_idx) const {
  const ImageNode& node = Node(image_id);
  if (point2D_idx >= node.correspondences.size()) {
    throw std::invalid_argument("correspondence graph: point2D " + std::to_string(point2D_idx) + " of image " +
                                std::to_string(image_id) + " out of range");
  }
  return node.correspondences[point2D_idx];
}

std::vector<TrackElement> CorrespondenceGraph::FindTransitiveCorrespondences(image_t image_id,
                                                                            point2D_t point2D_idx,
                                                                            size_t transitivity) const {
  const TrackElement start{image_id, point2D_idx};
  std::set<std::pair<image_t, point2D_t>> seen = {{image_id, point2D_idx}};
  std::vector<TrackElement> found;
  std::vector<TrackElement> frontier = {start};
  for (size_t hop = 0; hop < transitivity && !frontier.empty(); ++hop) {
    std::vector<TrackElement> next;
    for (const TrackElement& element : frontier) {
      for (const TrackElement& neighbour : FindCorrespondences(element.image_id, element.point2D_idx)) {
        if (seen.insert({neighbour.image_id, neighbour.point2D_idx}).second) {
          found.push_back(neighbour);
          next.push_back(neighbour);
        }
      }
    }
    frontier = std::move(next);
  }
  std::sort(found.begin(), found.end(), ElementLess);
  return found;
}

std::vector<FeatureMatch> CorrespondenceGraph::FindCorrespondencesBetweenImages(image_t image_id1,
                                                                               image_t image_id2) const {
  const ImageNode& node1 = Node(image_id1);
  Node(image_id2);
  std::vector<FeatureMatch> matches;
  for (point2D_t idx = 0; idx < node1.correspondences.size(); ++idx) {
    for (const TrackElement& element : node1.correspondences[idx]) {
      if (element.image_id == image_id2) matches.push_back({idx, element.point2D_idx});
    }
  }
  return matches;
}

CorrespondenceGraph BuildCorrespondenceGraph(const FeatureMatches& features,
                                             const std::vector<TwoViewGeometry>& geometries) {
  CorrespondenceGraph graph;
  for (const auto& [image_id, image] : features.images) graph.AddImage(image_id, image.keypoints.size());
  for (const TwoViewGeometry& geometry : geometries) {
    graph.AddCorrespondences(geometry.image_id1, geometry.image_id2, geometry.inlier_matches);
  }
  return graph;
}

}  // namespace mvg
