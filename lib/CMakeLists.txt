# One static library per layer; dependencies point down (see STYLE.md).
add_library(mvg_geometry
  geometry/rigid3d.cc
  geometry/rotation.cc)
target_link_libraries(mvg_geometry PUBLIC Eigen3::Eigen)

add_library(mvg_camera
  camera/camera.cc)
target_link_libraries(mvg_camera PUBLIC mvg_geometry)

add_library(mvg_util
  util/atomic_file.cc
  util/text.cc
  util/progress.cc)
target_link_libraries(mvg_util PUBLIC Threads::Threads)

add_library(mvg_scene
  scene/reconstruction.cc)
target_link_libraries(mvg_scene PUBLIC mvg_camera mvg_geometry)

add_library(mvg_io
  io/colmap_model.cc
  io/depth_map.cc
  io/bal.cc
  io/ply.cc)
target_link_libraries(mvg_io PUBLIC mvg_scene mvg_util)

# More formats register themselves in io/*.cmake (target_sources(mvg_io ...)),
# one fragment per area so that parallel work does not collide here.
file(GLOB MVG_IO_FRAGMENTS ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cmake)
foreach(fragment ${MVG_IO_FRAGMENTS})
  include(${fragment})
endforeach()

# Later layers add themselves here when their folder has a CMakeLists.txt.
foreach(layer solvers robust optim twoview features sfm calib)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()

# Evaluation against ground truth and reference models (needs twoview's ParallelFor).
add_subdirectory(eval)
