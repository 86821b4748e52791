# Nonlinear refinement with Ceres: cost functors (cost_functions.h),
# refiners for absolute/relative pose, F, H and points, and bundle adjustment
# over a Reconstruction (bundle_adjustment.h, reusing ReprojectionErrorCost).
add_library(mvg_optim camera_manifold.cc refine.cc bundle_adjustment.cc schur_lm.cc)
target_link_libraries(mvg_optim PUBLIC mvg_util mvg_camera mvg_geometry mvg_scene Ceres::ceres)
