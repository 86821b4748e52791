# mvg-render; lib/calib's target parsing (mvg_calib, no OpenCV) reads the ChArUco --board.
mvg_add_tool(render mvg_render.cc mvg_synth mvg_calib nlohmann_json::nlohmann_json)
