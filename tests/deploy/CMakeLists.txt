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
  # Both package tests build in BUILD-deb: one at a time.
  set_tests_properties(PackageDeb PROPERTIES TIMEOUT 2400 LABELS package
                       RESOURCE_LOCK aibo_package_build)

  # The same package installed by apt into a Debian 12 root, its maintainer
  # scripts run, its units started by systemd there (package_root_test.sh).
  # Registered wherever PackageDeb is, so that a machine where it cannot run
  # (not root, no mmdebstrap, no mirror) shows it skipped, with the reason.
  # Its name starts with PackageDeb so that the sanitizer stage's
  # `-E PackageDeb` leaves it out too: it tests the gcc tree's package.
  add_test(NAME PackageDebInstallRoot
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_root_test.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR})
  set_tests_properties(PackageDebInstallRoot PROPERTIES TIMEOUT 2400 LABELS "package;root"
                       SKIP_RETURN_CODE 77 RESOURCE_LOCK aibo_package_build)
else()
  message(WARNING "dpkg-deb or systemd-analyze missing: no package tests (Debian 12 has both)")
endif()
