# mvg-sfm (docs/sfm.md).
mvg_add_tool(sfm mvg_sfm.cc mvg_sfm mvg_features mvg_io nlohmann_json::nlohmann_json)
