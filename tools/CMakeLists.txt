add_library(mvg_tool_common STATIC tool_common.cc)
target_link_libraries(mvg_tool_common PUBLIC mvg_util mvg_camera)

# mvg_add_tool(NAME SOURCE LIBS...) builds build/bin/mvg-NAME and installs it.
function(mvg_add_tool name source)
  add_executable(mvg-${name} ${source})
  target_link_libraries(mvg-${name} PRIVATE mvg_tool_common CLI11::CLI11 ${ARGN})
  install(TARGETS mvg-${name} RUNTIME DESTINATION bin)
endfunction()

mvg_add_tool(model mvg_model.cc mvg_io nlohmann_json::nlohmann_json)

# Later tools register themselves in tools/*.cmake so that parallel work on
# different tools does not collide in this file.
file(GLOB MVG_TOOL_FRAGMENTS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${MVG_TOOL_FRAGMENTS})
  include(${fragment})
endforeach()
