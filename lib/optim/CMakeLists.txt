# Nonlinear refinement with Ceres: cost functors (cost_functions.h) and
# refiners for absolute/relative pose, F, H and points. Bundle adjustment
# belongs here too, reusing ReprojectionErrorCost.
add_library(mvg_optim refine.cc)
target_link_libraries(mvg_optim PUBLIC mvg_camera mvg_geometry Ceres::ceres)
