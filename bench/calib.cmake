mvg_add_bench(calib_bench SOURCES calib_bench.cc LIBS mvg_calib mvg_test_util ${OpenCV_LIBS} opencv_aruco)
target_include_directories(calib_bench PRIVATE ${OpenCV_INCLUDE_DIRS})
