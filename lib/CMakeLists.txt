# One static library per layer; dependencies point down (docs/architecture.md,
# checked by tests/layers/check_layers.cmake). Every layer is added unconditionally:
# a dependency that is missing stops the configure instead of silently
# dropping a layer and its tests.
add_library(mvg_util
  util/atomic_file.cc
  util/text.cc
  util/progress.cc
  util/thread_pool.cc)
target_link_libraries(mvg_util PUBLIC Threads::Threads)

add_library(mvg_geometry
  geometry/rigid3d.cc
  geometry/rotation.cc)
target_link_libraries(mvg_geometry PUBLIC Eigen3::Eigen)

add_library(mvg_camera
  camera/camera.cc)
target_link_libraries(mvg_camera PUBLIC mvg_geometry)

add_library(mvg_scene
  scene/reconstruction.cc
  scene/features.cc
  scene/correspondence_graph.cc)
target_link_libraries(mvg_scene PUBLIC mvg_camera mvg_geometry)

add_subdirectory(solvers)
add_subdirectory(robust)
add_subdirectory(optim)
add_subdirectory(io)
add_subdirectory(estimators)
add_subdirectory(calib)
add_subdirectory(eval)
add_subdirectory(sfm)
add_subdirectory(features)
