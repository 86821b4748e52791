# Robust estimation: samplers, LO-RANSAC (header templates) and the
# estimator adaptors around lib/solvers.
add_library(mvg_robust sampler.cc)
target_link_libraries(mvg_robust PUBLIC mvg_geometry)
if(TARGET mvg_solvers)
  target_sources(mvg_robust PRIVATE estimators.cc)
  target_link_libraries(mvg_robust PUBLIC mvg_solvers)
endif()
