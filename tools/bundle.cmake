# mvg-bundle (docs/bundle.md).
mvg_add_tool(bundle mvg_bundle.cc mvg_optim mvg_io nlohmann_json::nlohmann_json)
