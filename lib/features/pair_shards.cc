#include "lib/features/pair_shards.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "lib/io/features.h"

namespace mvg {
namespace {

bool SameImage(const ImageKeypoints& a, const ImageKeypoints& b) {
  if (a.image_id != b.image_id || a.camera_id != b.camera_id || a.name != b.name ||
      a.has_shape != b.has_shape || a.descriptor_dim != b.descriptor_dim ||
      a.keypoints.size() != b.keypoints.size() || a.descriptors != b.descriptors) {
    return false;
  }
  for (size_t k = 0; k < a.keypoints.size(); ++k) {
    const Keypoint& p = a.keypoints[k];
    const Keypoint& q = b.keypoints[k];
    if (p.xy != q.xy || p.scale != q.scale || p.orientation != q.orientation) return false;
  }
  return true;
}

// Sorts the records of every shard into one list by (image_id1, image_id2);
// false naming the two shards of a pair that appears twice (in either order).
template <typename Record>
bool MergeSortedRecords(std::vector<std::vector<Record>>* shards, const std::vector<std::string>& shard_names,
                        const char* what, std::vector<Record>* merged, std::string* error) {
  struct Entry {
    image_t low, high;
    size_t shard, index;
  };
  std::vector<Entry> entries;
  for (size_t s = 0; s < shards->size(); ++s) {
    for (size_t i = 0; i < (*shards)[s].size(); ++i) {
      const Record& r = (*shards)[s][i];
      entries.push_back({std::min(r.image_id1, r.image_id2), std::max(r.image_id1, r.image_id2), s, i});
    }
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.low != b.low ? a.low < b.low : a.high != b.high ? a.high < b.high : a.shard < b.shard;
  });
  for (size_t e = 1; e < entries.size(); ++e) {
    const Entry& a = entries[e - 1];
    const Entry& b = entries[e];
    if (a.low == b.low && a.high == b.high) {
      *error = "merge: " + std::string(what) + " of pair " + std::to_string(a.low) + " " + std::to_string(a.high) +
               " in " + shard_names[a.shard] + " and in " + shard_names[b.shard] +
               (a.shard == b.shard ? " (twice)" : "") + ": shards must not overlap";
      return false;
    }
  }
  merged->clear();
  merged->reserve(entries.size());
  for (const Entry& e : entries) merged->push_back(std::move((*shards)[e.shard][e.index]));
  return true;
}

}  // namespace

std::vector<ImagePairs> SplitPairs(const ImagePairs& pairs, int num_shards) {
  if (num_shards < 1) throw std::invalid_argument("SplitPairs: num_shards must be >= 1 (got " +
                                                  std::to_string(num_shards) + ")");
  std::vector<ImagePairs> shards(num_shards);
  const size_t base = pairs.size() / num_shards;
  const size_t extra = pairs.size() % num_shards;
  size_t begin = 0;
  for (size_t s = 0; s < shards.size(); ++s) {
    const size_t size = base + (s < extra ? 1 : 0);
    shards[s].assign(pairs.begin() + begin, pairs.begin() + begin + size);
    begin += size;
  }
  return shards;
}

std::string ShardPath(const std::string& path, int index, int num_shards) {
  const std::string tag = "." + std::to_string(index) + "-of-" + std::to_string(num_shards);
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  const bool has_extension = dot != std::string::npos && dot > 0 && (slash == std::string::npos || dot > slash + 1);
  if (!has_extension) return path + tag;
  return path.substr(0, dot) + tag + path.substr(dot);
}

bool MergeFeatureMatches(std::vector<FeatureMatches>* shards, const std::vector<std::string>& shard_names,
                         FeatureMatches* merged, std::string* error) {
  if (shard_names.size() != shards->size()) throw std::invalid_argument("MergeFeatureMatches: one name per shard");
  FeatureMatches result;
  std::map<image_t, size_t> first_shard;
  for (size_t s = 0; s < shards->size(); ++s) {
    for (auto& [id, image] : (*shards)[s].images) {
      const auto [it, inserted] = first_shard.emplace(id, s);
      if (inserted) {
        result.images.emplace(id, std::move(image));
      } else if (!SameImage(result.images.at(id), image)) {
        *error = "merge: image " + std::to_string(id) + " (" + image.name + ") differs between " +
                 shard_names[it->second] + " and " + shard_names[s] +
                 ": the shards must come from one feature set (same images and extraction options)";
        return false;
      }
    }
  }
  std::vector<std::vector<ImagePairMatches>> pairs;
  for (FeatureMatches& shard : *shards) pairs.push_back(std::move(shard.pairs));
  if (!MergeSortedRecords(&pairs, shard_names, "matches", &result.pairs, error)) return false;
  *merged = std::move(result);
  return true;
}

bool MergeTwoViewGeometries(std::vector<std::vector<TwoViewGeometry>>* shards,
                            const std::vector<std::string>& shard_names, std::vector<TwoViewGeometry>* merged,
                            std::string* error) {
  if (shard_names.size() != shards->size()) {
    throw std::invalid_argument("MergeTwoViewGeometries: one name per shard");
  }
  return MergeSortedRecords(shards, shard_names, "geometry", merged, error);
}

ShardFileKind DetectShardFileKind(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {0};
  in.read(magic, 8);
  if (in.gcount() == 8 && std::memcmp(magic, "MVGFEAT1", 8) == 0) return ShardFileKind::kMatches;
  if (in.gcount() == 8 && std::memcmp(magic, "MVGTVGS1", 8) == 0) return ShardFileKind::kGeometries;
  in.clear();
  in.seekg(0);
  std::string line;
  while (std::getline(in, line)) {
    const size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    const std::string word = line.substr(start, line.find_first_of(" \t\r", start) - start);
    if (word == "IMAGE" || word == "PAIR") return ShardFileKind::kMatches;
    if (word == "GEOMETRY") return ShardFileKind::kGeometries;
    return ShardFileKind::kUnknown;
  }
  return ShardFileKind::kUnknown;
}

bool MergeShardFiles(const std::vector<std::string>& shard_paths, const std::string& out_path,
                     const std::string& comment, MergeSummary* summary, std::string* error) {
  *summary = MergeSummary();
  if (shard_paths.empty()) {
    *error = "merge: no shard files";
    return false;
  }
  for (size_t i = 0; i < shard_paths.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (shard_paths[i] == shard_paths[j]) {
        *error = "merge: " + shard_paths[i] + " given twice";
        return false;
      }
    }
  }
  // The kind: the one every shard with records agrees on.
  ShardFileKind kind = ShardFileKind::kUnknown;
  std::string kind_source;
  for (const std::string& path : shard_paths) {
    std::ifstream probe(path);
    if (!probe) {
      *error = path + ": cannot open shard file";
      return false;
    }
    const ShardFileKind shard_kind = DetectShardFileKind(path);
    if (shard_kind == ShardFileKind::kUnknown) continue;
    if (kind != ShardFileKind::kUnknown && shard_kind != kind) {
      *error = "merge: " + path + " and " + kind_source +
               " are of different kinds (a matches file and a geometries file)";
      return false;
    }
    kind = shard_kind;
    kind_source = path;
  }
  if (kind == ShardFileKind::kUnknown) {
    // Only empty text shards: an empty geometries file is the one thing they can be.
    kind = ShardFileKind::kGeometries;
  }
  summary->kind = kind;
  if (kind == ShardFileKind::kMatches) {
    std::vector<FeatureMatches> shards(shard_paths.size());
    for (size_t s = 0; s < shard_paths.size(); ++s) {
      if (!ReadFeatureMatches(shard_paths[s], &shards[s], error)) return false;
    }
    FeatureMatches merged;
    if (!MergeFeatureMatches(&shards, shard_paths, &merged, error)) return false;
    summary->num_images = merged.images.size();
    summary->num_pairs = merged.pairs.size();
    return WriteFeatureMatches(merged, out_path, error, comment);
  }
  std::vector<std::vector<TwoViewGeometry>> shards(shard_paths.size());
  for (size_t s = 0; s < shard_paths.size(); ++s) {
    if (!ReadTwoViewGeometries(shard_paths[s], &shards[s], error)) return false;
  }
  std::vector<TwoViewGeometry> merged;
  if (!MergeTwoViewGeometries(&shards, shard_paths, &merged, error)) return false;
  summary->num_pairs = merged.size();
  return WriteTwoViewGeometries(merged, out_path, error, comment);
}

}  // namespace mvg
