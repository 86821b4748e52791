# Two-view geometry (COLMAP-style verification), absolute pose estimation,
# track building and track triangulation.
if(NOT TARGET mvg_solvers)
  return()
endif()
file(GLOB MVG_TWOVIEW_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(mvg_twoview ${MVG_TWOVIEW_SOURCES})
target_link_libraries(mvg_twoview PUBLIC mvg_io mvg_robust mvg_optim mvg_solvers mvg_scene mvg_camera mvg_geometry)
