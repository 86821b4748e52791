# mvg-match (docs/match.md).
mvg_add_tool(match mvg_match.cc mvg_features mvg_sfm mvg_io)
