if(TARGET mvg_calib_cv)
  mvg_add_test(calib_test SOURCES calib/calibrate_test.cc
    LIBS mvg_calib_cv mvg_test_util ${OpenCV_LIBS})
  mvg_add_test(calibrate_tool_test SOURCES calib/mvg_calibrate_test.cc
    LIBS mvg_calib_cv mvg_test_util ${OpenCV_LIBS})
  add_dependencies(calibrate_tool_test mvg-calibrate)
  if(TARGET mvg-render)
    add_dependencies(calibrate_tool_test mvg-render)
  endif()
endif()
