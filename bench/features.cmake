# lib/features: extraction per image and matching per pair beside OpenCV's
# BFMatcher and FLANN and FAISS (bench/features_bench.cc). FAISS is a
# benchmark comparison only, not a dependency of lib/ or the tools.
find_package(faiss REQUIRED)
find_package(OpenMP REQUIRED)
mvg_add_bench(features_bench SOURCES features_bench.cc LIBS mvg_features ${OpenCV_LIBS} faiss OpenMP::OpenMP_CXX)
target_compile_definitions(features_bench PRIVATE MVG_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")
# Keypoint accuracy beside COLMAP's (scripts/sift-accuracy): a plain program.
add_executable(sift_accuracy sift_accuracy.cc)
target_link_libraries(sift_accuracy PRIVATE mvg_eval mvg_features mvg_io)
set_target_properties(sift_accuracy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
