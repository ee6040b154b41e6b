# The Debian package, built and checked with dpkg-deb and systemd-analyze, its
# programs run from a scratch root (package_test.sh). It builds a tree of its
# own beside this one, BUILD-deb: the first run links every program there (the
# objects are the main build's, from ccache), later runs only what changed.
find_program(AIBO_DPKG_DEB dpkg-deb)
find_program(AIBO_SYSTEMD_ANALYZE systemd-analyze)
if(AIBO_DPKG_DEB AND AIBO_SYSTEMD_ANALYZE)
  add_test(NAME PackageDeb
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR})
  set_tests_properties(PackageDeb PROPERTIES TIMEOUT 2400 LABELS package)
else()
  message(WARNING "dpkg-deb or systemd-analyze missing: no package test (Debian 12 has both)")
endif()
