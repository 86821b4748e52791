# Estimators: two-view geometry and absolute pose, each a solver inside
# LO-RANSAC followed by Ceres refinement (solvers + robust + optim on the
# scene types).
add_library(mvg_estimators
  two_view_geometry.cc
  absolute_pose.cc)
target_link_libraries(mvg_estimators PUBLIC mvg_robust mvg_optim mvg_solvers mvg_scene mvg_camera mvg_geometry mvg_util)
