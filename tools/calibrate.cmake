mvg_add_tool(calibrate mvg_calibrate.cc mvg_calib_cv mvg_io nlohmann_json::nlohmann_json)
