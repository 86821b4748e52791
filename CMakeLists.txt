cmake_minimum_required(VERSION 3.22)
project(mvg VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(MVG_NATIVE "Build with -march=native (not portable)" OFF)
option(MVG_BUILD_TESTS "Build tests" ON)
option(MVG_BUILD_BENCH "Build benchmarks" ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# -DMVG_SANITIZE=address,undefined builds everything with those sanitizers
# (`make test-asan`, build dir build-asan); UBSan findings are errors.
set(MVG_SANITIZE "" CACHE STRING "Comma-separated -fsanitize= list (e.g. address,undefined); empty = none")
# MVG_SANITIZE_FLAGS come after the build type's -O3, so they win. -O1: the
# level ASan's authors advise, and about half the compile time of -O3 on the
# Eigen and Ceres code; -g1: line tables for the reports' stack traces, at a
# fraction of -g's cost (docs/reliability.md weighs the alternatives).
set(MVG_SANITIZE_FLAGS "-O1 -g1" CACHE STRING "Optimization and debug flags of the -DMVG_SANITIZE build")
if(MVG_SANITIZE)
  separate_arguments(mvg_sanitize_flags UNIX_COMMAND "${MVG_SANITIZE_FLAGS}")
  add_compile_options(-fsanitize=${MVG_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer ${mvg_sanitize_flags})
  add_link_options(-fsanitize=${MVG_SANITIZE})
  add_compile_definitions(MVG_SANITIZED=1)
endif()
# -DMVG_FUZZ=ON (clang only, build dir build-fuzz) builds the libFuzzer
# targets in fuzz/ with ASan and UBSan (`make fuzz`).
option(MVG_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(MVG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MVG_FUZZ needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-15)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MVG_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d aruco)

add_compile_definitions(MVG_VERSION="${PROJECT_VERSION}")

include_directories(${CMAKE_SOURCE_DIR})

add_subdirectory(lib)
add_subdirectory(synth)
add_subdirectory(tools)

if(MVG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MVG_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(MVG_FUZZ)
  add_subdirectory(fuzz)
endif()
