# lib/features retrieval, pair lists, shards and merge (issue #12).
mvg_add_test(retrieval_test SOURCES features/retrieval_test.cc LIBS mvg_features mvg_test_util)
add_dependencies(retrieval_test mvg-match mvg-render)
mvg_add_test(pair_shards_test SOURCES features/pair_shards_test.cc LIBS mvg_features mvg_test_util)
mvg_add_test(mvg_match_shards_test SOURCES features/mvg_match_shards_test.cc LIBS mvg_features mvg_test_util)
add_dependencies(mvg_match_shards_test mvg-match mvg-render)
