# Tests of lib/robust, lib/optim, lib/twoview, their formats and tools.
mvg_add_test(optim_test SOURCES optim/refine_test.cc LIBS mvg_optim mvg_test_util)
mvg_add_test(twoview_io_test SOURCES twoview/features_io_test.cc LIBS mvg_io mvg_test_util)
if(TARGET mvg_solvers)
  mvg_add_test(robust_test SOURCES robust/ransac_test.cc robust/estimators_test.cc
    LIBS mvg_robust mvg_test_util)
else()
  mvg_add_test(robust_test SOURCES robust/ransac_test.cc LIBS mvg_robust mvg_test_util)
endif()
if(TARGET mvg_twoview)
  mvg_add_test(twoview_test SOURCES twoview/twoview_test.cc LIBS mvg_twoview mvg_test_util)
endif()
