# The documents name only files that exist.
add_test(NAME DocsArchitectureNamesOnlyFilesThatExist
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/doc_paths_test.sh ${PROJECT_SOURCE_DIR}
          docs/ARCHITECTURE.md docs/TESTING.md)
