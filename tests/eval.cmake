# lib/eval (match scoring, model comparison), lib/io/colmap_database and mvg-eval.
mvg_add_test(eval_test SOURCES eval/match_scoring_test.cc eval/model_comparison_test.cc eval/keypoint_accuracy_test.cc
  LIBS mvg_eval mvg_test_util)
add_dependencies(eval_test mvg-render)
find_package(SQLite3 REQUIRED)
mvg_add_test(colmap_database_test SOURCES io/colmap_database_test.cc LIBS mvg_io mvg_test_util SQLite::SQLite3)
add_dependencies(colmap_database_test mvg-render)
mvg_add_test(eval_tool_test SOURCES eval/mvg_eval_test.cc LIBS mvg_eval mvg_test_util nlohmann_json::nlohmann_json)
add_dependencies(eval_tool_test mvg-eval mvg-render)
