// Which image pairs to match: every pair, a sliding window over the sorted
// images (video, turntables), or an explicit list (`NAME1 NAME2` a line, as
// COLMAP's matches_importer reads; docs/formats.md "Image pair list").
// Retrieval (lib/features/retrieval.h) produces the same pair vector.
//
// A pair is (id1, id2) with id1 < id2; every function returns pairs sorted
// and without duplicates.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "lib/scene/reconstruction.h"

namespace mvg {

using ImagePairs = std::vector<std::pair<image_t, image_t>>;

// Every pair of `image_ids` (any order, no duplicates): n (n - 1) / 2 pairs.
ImagePairs ExhaustivePairs(const std::vector<image_t>& image_ids);

// Each image with the next `overlap` images of `image_ids` in the given
// order (COLMAP's sequential_matcher without loop detection), overlap >= 1.
ImagePairs SequentialPairs(const std::vector<image_t>& image_ids, int overlap);

// Reads a pair list: `NAME1 NAME2` a line, '#' comments and blank lines
// skipped, names looked up in `id_by_name`; a pair given twice (in either
// order) is kept once. False with "FILE:LINE: what" for an unknown name, an
// image paired with itself, or a line without exactly two names.
bool ReadImagePairs(const std::string& path, const std::map<std::string, image_t>& id_by_name,
                    ImagePairs* pairs, std::string* error);

// Writes `pairs` as `NAME1 NAME2` lines after a '#' comment line (atomically).
bool WriteImagePairs(const ImagePairs& pairs, const std::map<image_t, std::string>& name_by_id,
                     const std::string& path, std::string* error, const std::string& comment = "");

// Sorts and removes duplicates; swaps pairs given with the larger id first.
void NormalizePairs(ImagePairs* pairs);

}  // namespace mvg
