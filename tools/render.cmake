# mvg-render; lib/calib's target type and parsing (mvg_target: no Ceres, no OpenCV) read --board.
mvg_add_tool(render mvg_render.cc mvg_synth mvg_target nlohmann_json::nlohmann_json)
