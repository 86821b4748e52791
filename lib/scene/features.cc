#include "lib/scene/features.h"

#include <algorithm>
#include <set>
#include <utility>

namespace mvg {

std::string FeatureMatches::Validate() const {
  for (const auto& [id, image] : images) {
    if (image.image_id != id) return "image " + std::to_string(id) + " is stored under another id";
    if (image.name.empty() || image.name.find_first_of(" \t\n\r") != std::string::npos) {
      return "image " + std::to_string(id) + ": name is empty or has whitespace: '" + image.name + "'";
    }
    if (image.descriptors.size() != image.keypoints.size() * image.descriptor_dim) {
      return "image " + std::to_string(id) + ": " + std::to_string(image.descriptors.size()) +
             " descriptor bytes for " + std::to_string(image.keypoints.size()) + " keypoints of dimension " +
             std::to_string(image.descriptor_dim);
    }
  }
  std::set<std::pair<image_t, image_t>> seen;
  for (const ImagePairMatches& pair : pairs) {
    const std::string name = "pair (" + std::to_string(pair.image_id1) + ", " + std::to_string(pair.image_id2) + ")";
    if (pair.image_id1 == pair.image_id2) return name + ": an image matched to itself";
    const auto it1 = images.find(pair.image_id1), it2 = images.find(pair.image_id2);
    if (it1 == images.end() || it2 == images.end()) return name + ": unknown image";
    const auto key = std::minmax(pair.image_id1, pair.image_id2);
    if (!seen.insert(key).second) return name + ": duplicate pair";
    for (const FeatureMatch& m : pair.matches) {
      if (m.point2D_idx1 >= it1->second.keypoints.size() || m.point2D_idx2 >= it2->second.keypoints.size()) {
        return name + ": match (" + std::to_string(m.point2D_idx1) + ", " + std::to_string(m.point2D_idx2) +
               ") out of range (" + std::to_string(it1->second.keypoints.size()) + ", " +
               std::to_string(it2->second.keypoints.size()) + " keypoints)";
      }
    }
  }
  return "";
}

}  // namespace mvg
