# Structure from motion: tracks over the match graph, triangulation of
# tracks, the whole-file jobs of mvg-essential, mvg-pnp and mvg-triangulate
# and the incremental mapper (incremental_mapper.h).
add_library(mvg_sfm
  tracks.cc
  track_triangulation.cc
  jobs.cc
  incremental_mapper.cc)
target_link_libraries(mvg_sfm PUBLIC mvg_estimators mvg_io mvg_robust mvg_optim mvg_solvers mvg_scene mvg_util)
