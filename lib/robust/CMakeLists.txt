# Robust estimation: samplers, LO-RANSAC (header templates) and the
# estimator adaptors around lib/solvers.
add_library(mvg_robust sampler.cc estimators.cc)
target_link_libraries(mvg_robust PUBLIC mvg_solvers mvg_geometry)
