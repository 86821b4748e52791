if(TARGET mvg_calib_cv)
  mvg_add_test(calib_test SOURCES calib/calibrate_test.cc
    LIBS mvg_calib_cv mvg_test_util ${OpenCV_LIBS})
  if(TARGET mvg_synth)
    # The end-to-end tests read mvg-render's corner truth (synth/ground_truth.h).
    mvg_add_test(calibrate_tool_test SOURCES calib/mvg_calibrate_test.cc
      LIBS mvg_calib_cv mvg_synth mvg_test_util ${OpenCV_LIBS})
    target_compile_definitions(calibrate_tool_test PRIVATE MVG_HAVE_SYNTH)
  else()
    mvg_add_test(calibrate_tool_test SOURCES calib/mvg_calibrate_test.cc
      LIBS mvg_calib_cv mvg_test_util ${OpenCV_LIBS})
  endif()
  add_dependencies(calibrate_tool_test mvg-calibrate)
  if(TARGET mvg-render)
    add_dependencies(calibrate_tool_test mvg-render)
  endif()
endif()
