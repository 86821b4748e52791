# mvg-essential, mvg-pnp, mvg-triangulate (docs/twoview.md).
if(TARGET mvg_twoview)
  mvg_add_tool(essential mvg_essential.cc mvg_twoview mvg_io)
  mvg_add_tool(pnp mvg_pnp.cc mvg_twoview mvg_io)
  mvg_add_tool(triangulate mvg_triangulate.cc mvg_twoview mvg_io)
endif()
