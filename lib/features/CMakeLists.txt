# Features: retrieval pair selection (VLAD over the images' own descriptors),
# pair lists, shards and the merge of shard outputs (docs/match.md).
add_library(mvg_features
  retrieval.cc
  pair_shards.cc)
target_link_libraries(mvg_features PUBLIC mvg_io mvg_scene mvg_util)
