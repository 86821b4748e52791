#include "lib/features/pair_selection.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "lib/util/atomic_file.h"
#include "lib/util/text.h"

namespace mvg {

void NormalizePairs(ImagePairs* pairs) {
  for (auto& pair : *pairs) {
    if (pair.first > pair.second) std::swap(pair.first, pair.second);
  }
  std::sort(pairs->begin(), pairs->end());
  pairs->erase(std::unique(pairs->begin(), pairs->end()), pairs->end());
}

ImagePairs ExhaustivePairs(const std::vector<image_t>& image_ids) {
  ImagePairs pairs;
  pairs.reserve(image_ids.size() * (image_ids.size() - (image_ids.empty() ? 0 : 1)) / 2);
  for (size_t i = 0; i < image_ids.size(); ++i) {
    for (size_t j = i + 1; j < image_ids.size(); ++j) pairs.emplace_back(image_ids[i], image_ids[j]);
  }
  NormalizePairs(&pairs);
  return pairs;
}

ImagePairs SequentialPairs(const std::vector<image_t>& image_ids, int overlap) {
  if (overlap < 1) throw std::invalid_argument("SequentialPairs: overlap must be >= 1 (got " + std::to_string(overlap) + ")");
  ImagePairs pairs;
  for (size_t i = 0; i < image_ids.size(); ++i) {
    for (size_t j = i + 1; j < image_ids.size() && j <= i + static_cast<size_t>(overlap); ++j) {
      pairs.emplace_back(image_ids[i], image_ids[j]);
    }
  }
  NormalizePairs(&pairs);
  return pairs;
}

bool ReadImagePairs(const std::string& path, const std::map<std::string, image_t>& id_by_name,
                    ImagePairs* pairs, std::string* error) {
  pairs->clear();
  try {
    TextReader reader(path);
    std::vector<std::string> tokens;
    while (reader.NextTokens(&tokens)) {
      if (tokens.size() != 2) reader.Fail("expected NAME1 NAME2, got " + std::to_string(tokens.size()) + " fields");
      image_t ids[2];
      for (int k = 0; k < 2; ++k) {
        const auto it = id_by_name.find(tokens[k]);
        if (it == id_by_name.end()) reader.Fail("unknown image '" + tokens[k] + "'");
        ids[k] = it->second;
      }
      if (ids[0] == ids[1]) reader.Fail("image '" + tokens[0] + "' paired with itself");
      pairs->emplace_back(ids[0], ids[1]);
    }
    // 0 bytes is a failed or interrupted write, not "no pairs" (#16: it
    // matched nothing and exited 0); a list with its header comment and no
    // pairs (an empty shard) stays valid.
    if (reader.line_number() == 0) throw ParseError(path + ": empty file (0 bytes)");
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
  NormalizePairs(pairs);
  return true;
}

bool WriteImagePairs(const ImagePairs& pairs, const std::map<image_t, std::string>& name_by_id,
                     const std::string& path, std::string* error, const std::string& comment) {
  std::ostringstream out;
  out << "# " << (comment.empty() ? "image pairs" : comment) << "\n";
  for (const auto& [id1, id2] : pairs) {
    const auto it1 = name_by_id.find(id1), it2 = name_by_id.find(id2);
    if (it1 == name_by_id.end() || it2 == name_by_id.end()) {
      *error = path + ": pair (" + std::to_string(id1) + ", " + std::to_string(id2) + ") names an unknown image";
      return false;
    }
    out << it1->second << ' ' << it2->second << '\n';
  }
  return WriteFileAtomic(path, out.str(), error);
}

}  // namespace mvg
