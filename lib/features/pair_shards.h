// Splitting a pair list (lib/features/pair_selection.h; the pairs file is
// written and read there) into shards that run as independent jobs, and
// merging the shards' outputs into the file one run would write.
//
// A pair list is sorted, without duplicates, and each pair has id1 < id2;
// mvg-match matches (and writes) pairs in that order, so the merge of the
// shards' outputs, sorted the same way, is the single run's output.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "lib/features/pair_selection.h"
#include "lib/scene/features.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {

// Splits `pairs` into `num_shards` consecutive runs whose sizes differ by at
// most one (the first shards take the extra pairs); shards are empty when
// there are fewer pairs than shards. Consecutive runs of a sorted list keep
// each shard's pairs on few first images. Throws std::invalid_argument when
// num_shards < 1.
std::vector<ImagePairs> SplitPairs(const ImagePairs& pairs, int num_shards);

// The path of shard `index` (1-based) of `num_shards`: "DIR/STEM.INDEX-of-N.EXT"
// for "DIR/STEM.EXT" (no extension: "PATH.INDEX-of-N").
std::string ShardPath(const std::string& path, int index, int num_shards);

// Joins shard outputs into the one file a single run over all their pairs
// writes: the images of every shard (each image must be identical wherever it
// appears: name, camera, keypoints, descriptors) and all pairs, sorted by
// (image_id1, image_id2). False with an error naming the shards (by
// `shard_names`, parallel to `shards`) for an image that differs between
// shards or a pair present in two shards. `shards` is consumed.
bool MergeFeatureMatches(std::vector<FeatureMatches>* shards, const std::vector<std::string>& shard_names,
                         FeatureMatches* merged, std::string* error);

// The same for two-view geometries files: all records sorted by
// (image_id1, image_id2); a pair in two shards is an error.
bool MergeTwoViewGeometries(std::vector<std::vector<TwoViewGeometry>>* shards,
                            const std::vector<std::string>& shard_names, std::vector<TwoViewGeometry>* merged,
                            std::string* error);

enum class ShardFileKind { kUnknown, kMatches, kGeometries };

// What a shard file holds: keypoints-and-matches (binary magic MVGFEAT1 or a
// first record IMAGE / PAIR) or two-view geometries (MVGTVGS1 or GEOMETRY);
// kUnknown for a text file without records (an empty shard's geometries) or
// anything else.
ShardFileKind DetectShardFileKind(const std::string& path);

struct MergeSummary {
  ShardFileKind kind = ShardFileKind::kUnknown;
  size_t num_images = 0;
  size_t num_pairs = 0;  // Pair or geometry records.
};

// Reads the shard files (all of one kind), merges them as above and writes
// `out_path` (text or binary by its name, like every mvg writer) with the
// `comment` a single run writes, through a temporary file. False with an
// error naming the file for unreadable or mixed shards or a file given
// twice (nothing written).
bool MergeShardFiles(const std::vector<std::string>& shard_paths, const std::string& out_path,
                     const std::string& comment, MergeSummary* summary, std::string* error);

}  // namespace mvg
