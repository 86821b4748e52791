# Bundle adjustment (lib/optim/bundle_adjustment.h) and mvg-bundle; the
# generated problems come from bench/bundle_problem.cc, compiled in here so
# that the tests do not depend on the benchmarks being built.
mvg_add_test(bundle_test SOURCES optim/bundle_adjustment_test.cc ${CMAKE_SOURCE_DIR}/bench/bundle_problem.cc
  LIBS mvg_optim mvg_io mvg_test_util)
mvg_add_test(bundle_tool_test SOURCES optim/mvg_bundle_test.cc ${CMAKE_SOURCE_DIR}/bench/bundle_problem.cc
  LIBS mvg_io mvg_test_util nlohmann_json::nlohmann_json)
add_dependencies(bundle_tool_test mvg-bundle)
# On the rig's ground truth (renders its scenes with mvg-render).
mvg_add_test(bundle_rendered_test SOURCES optim/bundle_rendered_test.cc ${CMAKE_SOURCE_DIR}/bench/bundle_problem.cc
  LIBS mvg_optim mvg_io mvg_test_util)
add_dependencies(bundle_rendered_test mvg-render)
# Our Levenberg-Marquardt (lib/optim/schur_lm.h) against Ceres, and the
# camera parameters' manifold both use (lib/optim/camera_manifold.h).
mvg_add_test(schur_lm_test SOURCES optim/schur_lm_test.cc optim/camera_manifold_test.cc
  ${CMAKE_SOURCE_DIR}/bench/bundle_problem.cc
  LIBS mvg_optim mvg_io mvg_test_util)
