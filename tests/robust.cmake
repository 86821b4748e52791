# Tests of lib/robust, lib/optim, lib/twoview, their formats and tools.
mvg_add_test(robust_test SOURCES robust/ransac_test.cc LIBS mvg_robust mvg_test_util)
