# lib/features: extraction per image and matching per pair beside OpenCV's
# BFMatcher and FLANN (bench/features_bench.cc).
mvg_add_bench(features_bench SOURCES features_bench.cc LIBS mvg_features ${OpenCV_LIBS})
target_compile_definitions(features_bench PRIVATE MVG_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")
