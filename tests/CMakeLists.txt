find_package(GTest REQUIRED)
include(GoogleTest)

# mvg_add_test(NAME SOURCES... LIBS ...) builds one GoogleTest binary whose
# tests ctest lists one by one. Tests read ../shared/data through MVG_DATA_DIR
# and find the tools through MVG_BIN_DIR.
function(mvg_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    MVG_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
    MVG_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
    MVG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_library(mvg_test_util STATIC test_util.cc)
target_link_libraries(mvg_test_util PUBLIC mvg_io GTest::gtest)
target_compile_definitions(mvg_test_util PUBLIC
  MVG_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
  MVG_BIN_DIR="${CMAKE_BINARY_DIR}/bin")

mvg_add_test(geometry_test SOURCES geometry/rigid3d_test.cc geometry/rotation_test.cc
  LIBS mvg_geometry mvg_test_util)
mvg_add_test(camera_test SOURCES camera/camera_test.cc
  LIBS mvg_camera mvg_test_util Ceres::ceres ${OpenCV_LIBS})
mvg_add_test(scene_test SOURCES scene/reconstruction_test.cc scene/correspondence_graph_test.cc
  LIBS mvg_scene mvg_test_util)
mvg_add_test(io_test SOURCES io/colmap_model_test.cc io/bal_test.cc io/ply_test.cc io/text_test.cc
  LIBS mvg_io mvg_test_util)
mvg_add_test(tools_test SOURCES tools/mvg_model_test.cc LIBS mvg_io mvg_test_util)
add_dependencies(tools_test mvg-model)

# Later layers register their tests in tests/*.cmake, one file each, so that
# parallel work does not collide in this file.
file(GLOB MVG_TEST_FRAGMENTS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${MVG_TEST_FRAGMENTS})
  include(${fragment})
endforeach()

# The layering of lib/ (docs/architecture.md): no folder includes one above it.
add_test(NAME LayerIncludes COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_layers.cmake)
# No two draws from a generator whose order is the compiler's (the arguments
# of one call, the operands of one operator): the same seed must give the
# same data under gcc and clang (docs/reliability.md).
add_test(NAME Lint.OneDrawPerCall COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/lint/one_draw_per_call.py ${CMAKE_SOURCE_DIR})
