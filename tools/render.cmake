mvg_add_tool(render mvg_render.cc mvg_synth nlohmann_json::nlohmann_json)
