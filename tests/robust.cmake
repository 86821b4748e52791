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
if(TARGET mvg_twoview)
  # The synthetic scene with ground truth, as a library for the end-to-end
  # tests and as the twoview-synth helper (build/bin) for the demo.
  add_library(mvg_twoview_synthetic STATIC twoview/synthetic_scene.cc)
  target_link_libraries(mvg_twoview_synthetic PUBLIC mvg_io)
  add_executable(twoview-synth twoview/twoview_synth.cc)
  target_link_libraries(twoview-synth PRIVATE mvg_twoview_synthetic)
endif()
if(TARGET mvg_twoview AND TARGET mvg-essential)
  mvg_add_test(twoview_tools_test SOURCES twoview/tools_test.cc LIBS mvg_twoview_synthetic mvg_test_util)
  add_dependencies(twoview_tools_test mvg-essential mvg-pnp mvg-triangulate)
endif()
