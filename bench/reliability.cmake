# The front-end files of a large synthetic scene (keypoints with descriptors,
# true matches and geometries, from bundle_gen's truth) for scripts/tool-memory.
add_executable(matches_gen matches_gen.cc)
target_link_libraries(matches_gen PRIVATE mvg_io)
set_target_properties(matches_gen PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
