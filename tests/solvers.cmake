# Solver tests: every tests/solvers/*_test.cc in one binary.
file(GLOB MVG_SOLVERS_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/solvers/*_test.cc)
mvg_add_test(solvers_test SOURCES ${MVG_SOLVERS_TEST_SOURCES}
  LIBS mvg_solvers mvg_test_util ${OpenCV_LIBS})
