# Tests of lib/robust, lib/optim, lib/estimators, lib/sfm, their formats and
# the two-view tools.
mvg_add_test(optim_test SOURCES optim/refine_test.cc LIBS mvg_optim mvg_test_util)
mvg_add_test(twoview_io_test SOURCES twoview/features_io_test.cc LIBS mvg_io mvg_test_util)
mvg_add_test(robust_test SOURCES robust/ransac_test.cc robust/estimators_test.cc
  LIBS mvg_robust mvg_test_util)
mvg_add_test(twoview_test SOURCES twoview/twoview_test.cc LIBS mvg_sfm mvg_test_util)

# The synthetic scene with ground truth, as a library for the end-to-end
# tests and as the twoview-synth helper (build/bin) for the demo.
add_library(mvg_twoview_synthetic STATIC twoview/synthetic_scene.cc)
target_link_libraries(mvg_twoview_synthetic PUBLIC mvg_io)
add_executable(twoview-synth twoview/twoview_synth.cc)
target_link_libraries(twoview-synth PRIVATE mvg_twoview_synthetic)

mvg_add_test(twoview_tools_test SOURCES twoview/tools_test.cc LIBS mvg_twoview_synthetic mvg_optim mvg_test_util)
add_dependencies(twoview_tools_test mvg-essential mvg-pnp mvg-triangulate mvg-render)

mvg_add_test(robust_opencv_test SOURCES robust/opencv_compare_test.cc LIBS mvg_sfm mvg_test_util ${OpenCV_LIBS})

# Two-view accuracy against the gold standard on a rendered courtyard.
mvg_add_test(estimators_test SOURCES estimators/two_view_accuracy_test.cc
  LIBS mvg_estimators mvg_twoview_synthetic mvg_test_util)
add_dependencies(estimators_test mvg-render)
