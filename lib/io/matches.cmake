# Formats of the two-view, PnP and triangulation tools (docs/twoview.md).
target_sources(mvg_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/io/features.cc)
