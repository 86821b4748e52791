find_package(benchmark REQUIRED)

# Benchmarks register themselves in bench/*.cmake, one file per area, so that
# parallel work does not collide here. Binaries go to build/bench/.
function(mvg_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()

file(GLOB MVG_BENCH_FRAGMENTS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${MVG_BENCH_FRAGMENTS})
  include(${fragment})
endforeach()
