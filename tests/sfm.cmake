# lib/sfm's incremental mapper and mvg-sfm (docs/sfm.md).
mvg_add_test(incremental_mapper_test SOURCES sfm/incremental_mapper_test.cc LIBS mvg_sfm mvg_eval mvg_test_util)
add_dependencies(incremental_mapper_test mvg-render)
mvg_add_test(mvg_sfm_test SOURCES sfm/mvg_sfm_test.cc LIBS mvg_sfm mvg_eval mvg_test_util nlohmann_json::nlohmann_json)
add_dependencies(mvg_sfm_test mvg-sfm mvg-render)
