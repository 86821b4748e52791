# Features: SIFT extraction (OpenCV) and descriptor matching (docs/match.md);
# retrieval pair selection, pair shards and the merge of shard outputs
# (docs/retrieval.md). The only layer besides calib that links OpenCV's image modules.
add_library(mvg_features
  sift.cc
  matching.cc
  pair_selection.cc
  verification_filter.cc
  retrieval.cc
  pair_shards.cc)
target_link_libraries(mvg_features PUBLIC mvg_io mvg_scene mvg_util PRIVATE opencv_core opencv_imgproc opencv_imgcodecs
  opencv_features2d)
# The Hamming distances of cascade hashing: one POPCNT instruction per word
# (every x86-64 CPU since 2008 has it) instead of the generic bit trick.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(matching.cc PROPERTIES COMPILE_OPTIONS "-mpopcnt")
endif()
