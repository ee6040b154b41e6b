# What `cmake --install` puts where, and the Debian package CPack makes of it
# (deploy/package.sh builds it with CMAKE_INSTALL_PREFIX=/usr). The programs'
# own install() rules sit beside their targets; this file adds the example
# configs, the systemd units, the bash completion and the docs.
#
# Layout with prefix /usr (GNUInstallDirs):
#   /usr/bin/                      aibod, rcode-bridge, aibo-sim, aiboctl, aibo-joy,
#                                  aibo-dash, aibo-teacher
#   /etc/aibo-learn/               aibod.toml, actions-ers210.toml, aibo-sim.toml,
#                                  aibo-dash.env, robots/{aibo1,sim}.toml (conffiles:
#                                  the services read them, the admin edits them)
#   /usr/lib/systemd/system/       aibod, rcode-bridge@, aibo-dash, aibo-sim units
#   /usr/share/bash-completion/completions/aiboctl
#   /usr/share/doc/aibo-learn/     README.md, LAB.md, CLIENTS.md; examples/ holds
#                                  clients.toml and joy-default.toml, which are a
#                                  person's files (~/.config, aibo-joy --config),
#                                  not the machine's, so no program reads them
#                                  from /etc.
set(AIBO_CONF_DIR "${CMAKE_INSTALL_FULL_SYSCONFDIR}/aibo-learn")
set(AIBO_BIN_DIR "${CMAKE_INSTALL_FULL_BINDIR}")
set(AIBO_DOC_REL_DIR "${CMAKE_INSTALL_DATAROOTDIR}/doc/aibo-learn")
set(AIBO_DOC_DIR "${CMAKE_INSTALL_PREFIX}/${AIBO_DOC_REL_DIR}")
set(AIBO_SYSTEMD_UNIT_DIR "${CMAKE_INSTALL_PREFIX}/lib/systemd/system"
    CACHE PATH "Where the systemd units are installed")

set(AIBO_CONFFILES
  aibod.toml
  actions-ers210.toml
  aibo-sim.toml
  aibo-dash.env)
foreach(f ${AIBO_CONFFILES})
  install(FILES ${PROJECT_SOURCE_DIR}/deploy/${f} DESTINATION ${AIBO_CONF_DIR})
endforeach()
set(AIBO_ROBOT_CONFFILES robots/aibo1.toml robots/sim.toml)
foreach(f ${AIBO_ROBOT_CONFFILES})
  install(FILES ${PROJECT_SOURCE_DIR}/deploy/${f} DESTINATION ${AIBO_CONF_DIR}/robots)
endforeach()
list(APPEND AIBO_CONFFILES ${AIBO_ROBOT_CONFFILES})

# The units name the installed programs and configs, so they are made from
# templates with this tree's directories.
foreach(unit aibod.service rcode-bridge@.service aibo-dash.service aibo-sim.service)
  configure_file(${PROJECT_SOURCE_DIR}/deploy/systemd/${unit}.in
                 ${CMAKE_BINARY_DIR}/systemd/${unit} @ONLY)
  install(FILES ${CMAKE_BINARY_DIR}/systemd/${unit} DESTINATION ${AIBO_SYSTEMD_UNIT_DIR})
endforeach()

# bash-completion loads a completion on demand by the command's name.
install(FILES ${PROJECT_SOURCE_DIR}/deploy/aiboctl.bash-completion
        DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/bash-completion/completions
        RENAME aiboctl)

install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/LAB.md
              ${PROJECT_SOURCE_DIR}/docs/CLIENTS.md
        DESTINATION ${AIBO_DOC_REL_DIR})
install(FILES ${PROJECT_SOURCE_DIR}/deploy/clients.toml
              ${PROJECT_SOURCE_DIR}/deploy/joy-default.toml
        DESTINATION ${AIBO_DOC_REL_DIR}/examples)

# The Debian package: aibo-learn_<version>_amd64.deb.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME aibo-learn)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "teach a pet robot (Sony AIBO ERS-210 or a simulator) by reinforcement learning")
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "aibod, the learner daemon, with its robot bridge, simulated robot, command\n\
line, remote control, dashboard and experiment runner. A person teaches the\n\
robot sequences of actions by remote control, praise and scolding.")
set(CPACK_PACKAGE_CONTACT "aibo-learn maintainers <aibo-learn@example.org>")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_STRIP_FILES ON)
# The runtime libraries, as dpkg-shlibdeps finds them in the binaries; adduser
# for postinst.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "bash-completion")

set(conffiles "")
foreach(f ${AIBO_CONFFILES})
  string(APPEND conffiles "${AIBO_CONF_DIR}/${f}\n")
endforeach()
file(WRITE ${CMAKE_BINARY_DIR}/debian/conffiles "${conffiles}")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
  ${CMAKE_BINARY_DIR}/debian/conffiles
  ${PROJECT_SOURCE_DIR}/deploy/debian/postinst
  ${PROJECT_SOURCE_DIR}/deploy/debian/prerm
  ${PROJECT_SOURCE_DIR}/deploy/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
