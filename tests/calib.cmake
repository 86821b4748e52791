mvg_add_test(calib_test SOURCES calib/calibrate_test.cc
  LIBS mvg_calib_cv mvg_test_util ${OpenCV_LIBS})
# The end-to-end tests read mvg-render's corner truth (synth/ground_truth.h).
mvg_add_test(calibrate_tool_test SOURCES calib/mvg_calibrate_test.cc
  LIBS mvg_calib_cv mvg_synth mvg_test_util ${OpenCV_LIBS})
add_dependencies(calibrate_tool_test mvg-calibrate mvg-render)
