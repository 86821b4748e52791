// Extraction per image and matching per image pair, ours beside OpenCV's on
// the same data: two neighbouring Lund door photos (../shared/data, 1296x1936,
// 8192 keypoints each with the default options).
// - extraction: ExtractSift (OpenCV SIFT + octave filter + RootSIFT uint8)
//   beside cv::SIFT::detectAndCompute alone;
// - matching, ratio test + mutual best on the same RootSIFT descriptors:
//   our cascade hashing (per-image index built outside the loop, as mvg-match
//   builds it once per image; the build is its own row), our brute force
//   (float GEMM), cv::BFMatcher knnMatch k=2 both ways, and OpenCV FLANN
//   (4 randomized kd-trees, 32 checks, index per image built outside the loop)
//   knnSearch k=2 both ways; FAISS (libfaiss-dev 1.7.3): the exact flat L2
//   index (BLAS), HNSW (M = 32, efSearch 64) and IVF-flat (64 lists, 8
//   probed), each index per image built outside the loop (the HNSW build is its
//   own row), one OpenMP thread. Counters: matches found.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/flann.hpp>
#include <opencv2/imgcodecs.hpp>

#include <faiss/IndexFlat.h>
#include <faiss/IndexHNSW.h>
#include <faiss/IndexIVFFlat.h>
#include <omp.h>

#include "lib/features/matching.h"
#include "lib/features/sift.h"

namespace mvg {
namespace {

const std::string kImage1 = MVG_DATA_DIR "/lund_door/images/DSC_0001.JPG";
const std::string kImage2 = MVG_DATA_DIR "/lund_door/images/DSC_0002.JPG";

struct Data {
  GreyImage grey1;
  ImageKeypoints image1, image2;
  cv::Mat float1, float2;  // RootSIFT uint8 as float rows.
  Data() {
    std::string error;
    GreyImage grey2;
    if (!ReadGreyImage(kImage1, &grey1, &error) || !ReadGreyImage(kImage2, &grey2, &error)) {
      throw std::runtime_error(error);
    }
    SetOpenCvSingleThreaded();
    ExtractSift(grey1, SiftOptions(), &image1);
    ExtractSift(grey2, SiftOptions(), &image2);
    image1.image_id = 1;
    image2.image_id = 2;
    cv::Mat(static_cast<int>(image1.keypoints.size()), 128, CV_8UC1, image1.descriptors.data()).convertTo(float1, CV_32F);
    cv::Mat(static_cast<int>(image2.keypoints.size()), 128, CV_8UC1, image2.descriptors.data()).convertTo(float2, CV_32F);
  }
};

const Data& GetData() {
  static const Data data;
  return data;
}

void BM_ExtractSift(benchmark::State& state) {
  const Data& data = GetData();
  ImageKeypoints keypoints;
  for (auto _ : state) ExtractSift(data.grey1, SiftOptions(), &keypoints);
  state.counters["keypoints"] = keypoints.keypoints.size();
}
BENCHMARK(BM_ExtractSift)->Unit(benchmark::kMillisecond);

void BM_OpenCvSiftDetectAndCompute(benchmark::State& state) {
  const Data& data = GetData();
  const cv::Mat image(data.grey1.height, data.grey1.width, CV_8UC1, const_cast<uint8_t*>(data.grey1.pixels.data()));
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(8192);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) sift->detectAndCompute(image, cv::noArray(), keypoints, descriptors);
  state.counters["keypoints"] = keypoints.size();
}
BENCHMARK(BM_OpenCvSiftDetectAndCompute)->Unit(benchmark::kMillisecond);

void RunOurs(benchmark::State& state, MatcherType type) {
  const Data& data = GetData();
  MatchingOptions options;
  options.matcher = type;
  const Matcher matcher(options, {&data.image1, &data.image2}, 1);
  size_t num_matches = 0;
  for (auto _ : state) num_matches = matcher.Match(0, 1).size();
  state.counters["matches"] = num_matches;
}
void BM_MatchCascadeHash(benchmark::State& state) { RunOurs(state, MatcherType::kCascadeHash); }
void BM_MatchBruteForceGemm(benchmark::State& state) { RunOurs(state, MatcherType::kBruteForce); }
BENCHMARK(BM_MatchCascadeHash)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MatchBruteForceGemm)->Unit(benchmark::kMillisecond);

void BM_CascadeHashIndexOfTwoImages(benchmark::State& state) {
  const Data& data = GetData();
  for (auto _ : state) {
    const Matcher matcher(MatchingOptions(), {&data.image1, &data.image2}, 1);
    benchmark::DoNotOptimize(&matcher);
  }
}
BENCHMARK(BM_CascadeHashIndexOfTwoImages)->Unit(benchmark::kMillisecond);

// Ratio test (0.8 on L2 distances) both ways and the mutual check, from two
// k = 2 nearest-neighbour lists.
size_t MutualRatioMatches(const std::vector<std::vector<cv::DMatch>>& m12,
                          const std::vector<std::vector<cv::DMatch>>& m21) {
  auto best = [](const std::vector<cv::DMatch>& knn) {
    if (knn.empty()) return -1;
    if (knn.size() > 1 && !(knn[0].distance < 0.8f * knn[1].distance)) return -1;
    return knn[0].trainIdx;
  };
  size_t count = 0;
  for (size_t i = 0; i < m12.size(); ++i) {
    const int j = best(m12[i]);
    if (j >= 0 && best(m21[j]) == static_cast<int>(i)) ++count;
  }
  return count;
}

void BM_OpenCvBFMatcher(benchmark::State& state) {
  const Data& data = GetData();
  cv::BFMatcher matcher(cv::NORM_L2);
  size_t num_matches = 0;
  for (auto _ : state) {
    std::vector<std::vector<cv::DMatch>> m12, m21;
    matcher.knnMatch(data.float1, data.float2, m12, 2);
    matcher.knnMatch(data.float2, data.float1, m21, 2);
    num_matches = MutualRatioMatches(m12, m21);
  }
  state.counters["matches"] = num_matches;
}
BENCHMARK(BM_OpenCvBFMatcher)->Unit(benchmark::kMillisecond);

void BM_OpenCvFlannKdTrees(benchmark::State& state) {
  const Data& data = GetData();
  cv::flann::Index index1(data.float1, cv::flann::KDTreeIndexParams(4));
  cv::flann::Index index2(data.float2, cv::flann::KDTreeIndexParams(4));
  size_t num_matches = 0;
  auto knn = [](cv::flann::Index& index, const cv::Mat& queries) {
    cv::Mat indices, dists;
    index.knnSearch(queries, indices, dists, 2, cv::flann::SearchParams(32));
    std::vector<std::vector<cv::DMatch>> out(queries.rows);
    for (int i = 0; i < queries.rows; ++i) {
      for (int k = 0; k < 2; ++k) {
        out[i].emplace_back(i, indices.at<int>(i, k), std::sqrt(dists.at<float>(i, k)));
      }
    }
    return out;
  };
  for (auto _ : state) num_matches = MutualRatioMatches(knn(index2, data.float1), knn(index1, data.float2));
  state.counters["matches"] = num_matches;
}
BENCHMARK(BM_OpenCvFlannKdTrees)->Unit(benchmark::kMillisecond);

// The two nearest neighbours in `index` of every row of `queries`, as the
// k = 2 lists MutualRatioMatches takes (FAISS gives squared L2 distances).
std::vector<std::vector<cv::DMatch>> FaissKnn(const faiss::Index& index, const cv::Mat& queries) {
  const int n = queries.rows;
  std::vector<float> distances(2 * n);
  std::vector<faiss::Index::idx_t> labels(2 * n);
  index.search(n, queries.ptr<float>(), 2, distances.data(), labels.data());
  std::vector<std::vector<cv::DMatch>> out(n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 2; ++k) {
      if (labels[2 * i + k] >= 0) {
        out[i].emplace_back(i, static_cast<int>(labels[2 * i + k]), std::sqrt(distances[2 * i + k]));
      }
    }
  }
  return out;
}

// One FAISS index per image, built by `make_index` outside the timed loop.
template <typename MakeIndex>
void RunFaiss(benchmark::State& state, MakeIndex make_index) {
  const Data& data = GetData();
  omp_set_num_threads(1);
  const auto index1 = make_index(data.float1);
  const auto index2 = make_index(data.float2);
  size_t num_matches = 0;
  for (auto _ : state) {
    num_matches = MutualRatioMatches(FaissKnn(*index2, data.float1), FaissKnn(*index1, data.float2));
  }
  state.counters["matches"] = num_matches;
}

std::unique_ptr<faiss::Index> FaissFlat(const cv::Mat& rows) {
  auto index = std::make_unique<faiss::IndexFlatL2>(128);
  index->add(rows.rows, rows.ptr<float>());
  return index;
}

std::unique_ptr<faiss::Index> FaissHnsw(const cv::Mat& rows) {
  auto index = std::make_unique<faiss::IndexHNSWFlat>(128, 32);
  index->hnsw.efSearch = 64;
  index->add(rows.rows, rows.ptr<float>());
  return index;
}

// IVF-flat with its coarse quantizer (owned by the index).
std::unique_ptr<faiss::Index> FaissIvf(const cv::Mat& rows) {
  auto index = std::make_unique<faiss::IndexIVFFlat>(new faiss::IndexFlatL2(128), 128, 64);
  index->own_fields = true;
  index->train(rows.rows, rows.ptr<float>());
  index->add(rows.rows, rows.ptr<float>());
  index->nprobe = 8;
  return index;
}

void BM_FaissFlatL2(benchmark::State& state) { RunFaiss(state, FaissFlat); }
void BM_FaissHnswFlat(benchmark::State& state) { RunFaiss(state, FaissHnsw); }
void BM_FaissIvfFlat(benchmark::State& state) { RunFaiss(state, FaissIvf); }
BENCHMARK(BM_FaissFlatL2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FaissHnswFlat)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FaissIvfFlat)->Unit(benchmark::kMillisecond);

void BM_FaissHnswIndexOfTwoImages(benchmark::State& state) {
  const Data& data = GetData();
  omp_set_num_threads(1);
  for (auto _ : state) {
    auto index1 = FaissHnsw(data.float1);
    auto index2 = FaissHnsw(data.float2);
    benchmark::DoNotOptimize(index1.get());
    benchmark::DoNotOptimize(index2.get());
  }
}
BENCHMARK(BM_FaissHnswIndexOfTwoImages)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvg

BENCHMARK_MAIN();
