# shellcheck shell=bash
# Sourced by the package tests: what the package must hold, and
# package_deb SOURCE_DIR BUILD_DIR LOG, which prints the path of the .deb to test. With AIBO_PACKAGE_DEB=FILE that file (e.g. the
# Release package: AIBO_PACKAGE_DEB=$(bash deploy/package.sh)); else
# deploy/package.sh builds it in BUILD-deb, RelWithDebInfo, so the main
# build's objects are ccache hits (ccache's base_dir makes paths relative to
# the build tree, so the tree sits beside BUILD, at its depth). On a failed
# build it prints LOG's tail and returns 1.
package_deb() {
  if [ -n "${AIBO_PACKAGE_DEB:-}" ]; then
    echo "$AIBO_PACKAGE_DEB"
    return 0
  fi
  AIBO_PACKAGE_BUILD_DIR="$2-deb" AIBO_PACKAGE_BUILD_TYPE=RelWithDebInfo \
    nice bash "$1/deploy/package.sh" 2>"$3" || {
    tail -30 "$3" >&2
    echo "deploy/package.sh failed" >&2
    return 1
  }
}

# The package's conffiles (one a line) and programs.
# shellcheck disable=SC2034 # used by the scripts that source this file
package_conffiles="/etc/aibo-learn/aibod.toml
/etc/aibo-learn/actions-ers210.toml
/etc/aibo-learn/aibo-sim.toml
/etc/aibo-learn/aibo-dash.env
/etc/aibo-learn/robots/aibo1.toml
/etc/aibo-learn/robots/sim.toml"
# shellcheck disable=SC2034
package_binaries="aibod rcode-bridge aibo-sim aiboctl aibo-joy aibo-dash aibo-teacher"
