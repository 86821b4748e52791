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
