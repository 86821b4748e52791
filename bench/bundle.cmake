# Bundle adjustment: the problem generator (also compiled into the tests) and
# the cost-function benchmark (analytic vs autodiff Jacobians).
if(TARGET mvg_optim)
  add_executable(bundle_gen bundle_gen.cc bundle_problem.cc)
  target_link_libraries(bundle_gen PRIVATE mvg_io mvg_tool_common CLI11::CLI11)
  set_target_properties(bundle_gen PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  mvg_add_bench(bundle_bench SOURCES bundle_bench.cc bundle_problem.cc LIBS mvg_optim)
endif()
