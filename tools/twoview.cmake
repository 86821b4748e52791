# mvg-essential, mvg-pnp, mvg-triangulate (docs/twoview.md).
mvg_add_tool(essential mvg_essential.cc mvg_sfm mvg_io)
mvg_add_tool(pnp mvg_pnp.cc mvg_sfm mvg_io)
mvg_add_tool(triangulate mvg_triangulate.cc mvg_sfm mvg_io)
