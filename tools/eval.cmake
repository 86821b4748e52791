# mvg-eval: model comparison and ground-truth match scoring (docs/eval.md).
mvg_add_tool(eval mvg_eval.cc mvg_eval mvg_eval_plots mvg_io nlohmann_json::nlohmann_json)
