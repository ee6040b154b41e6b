# One folder per client, as under clients/.
foreach(client common aiboctl joy dash teacher)
  add_subdirectory(${client})
endforeach()
