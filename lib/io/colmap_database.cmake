# COLMAP 3.8 database.db reader/writer (lib/io/colmap_database.h), SQLite 3.
find_package(SQLite3 REQUIRED)
target_sources(mvg_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/io/colmap_database.cc)
target_link_libraries(mvg_io PRIVATE SQLite::SQLite3)
