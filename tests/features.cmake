# lib/features (SIFT, matching, pair selection, verification rules) and mvg-match.
mvg_add_test(features_test SOURCES features/sift_test.cc features/matching_test.cc features/verification_filter_test.cc
  LIBS mvg_features mvg_test_util ${OpenCV_LIBS})
add_dependencies(features_test mvg-render)
find_package(SQLite3 REQUIRED)
mvg_add_test(mvg_match_test SOURCES features/mvg_match_test.cc LIBS mvg_eval mvg_io mvg_test_util SQLite::SQLite3)
add_dependencies(mvg_match_test mvg-match mvg-render)
