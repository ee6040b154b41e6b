#!/usr/bin/env bash
# The Debian package, built and taken apart with the real tools.
# deploy/package.sh builds it in BUILD-deb (package_deb.sh). Its control fields,
# conffiles, maintainer scripts and file list are checked; it is extracted with
# dpkg-deb -x into a scratch root, whose aibod, aibo-sim, rcode-bridge and
# aiboctl then run together from their installed configs; systemd-analyze
# verifies the installed units in that root and scores aibod.service's
# hardening.
#
# Usage: package_test.sh SOURCE_DIR BUILD_DIR
# With AIBO_PACKAGE_DEB=FILE it checks that package instead of building one
# (e.g. the Release package: AIBO_PACKAGE_DEB=$(bash deploy/package.sh)).
set -euo pipefail
src=$1
build=$2
tmp=$(mktemp -d "${TMPDIR:-/tmp}/aibo-package-test.XXXXXX")
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}

# --- build ------------------------------------------------------------------
. "$src/tests/deploy/package_deb.sh"
deb=$(package_deb "$src" "$build" "$tmp/package.log") || fail "no package to test"
version=$(sed -n 's/^project(aibo_learn VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
[ "$(basename "$deb")" = "aibo-learn_${version}_amd64.deb" ] ||
  fail "package.sh printed '$deb', expected .../aibo-learn_${version}_amd64.deb"
[ -f "$deb" ] || fail "no file at $deb"

# --- control fields ---------------------------------------------------------
field() { dpkg-deb -f "$deb" "$1"; }
[ "$(field Package)" = aibo-learn ] || fail "Package: $(field Package)"
[ "$(field Version)" = "$version" ] || fail "Version: $(field Version)"
[ "$(field Architecture)" = amd64 ] || fail "Architecture: $(field Architecture)"
depends=$(field Depends)
echo "Depends: $depends"
# Computed by dpkg-shlibdeps: the runtime libraries the binaries link, with
# versions, and no development package.
for lib in 'adduser' 'libc6 \(>= ' 'libgrpc\+\+' 'libprotobuf[0-9]' 'libsqlite3-' 'libsystemd0'; do
  grep -Eq "(^|, )$lib" <<<"$depends" || fail "Depends lacks $lib: $depends"
done
if grep -q -- '-dev' <<<"$depends"; then fail "Depends names a -dev package: $depends"; fi

# --- maintainer scripts and conffiles --------------------------------------
dpkg-deb -e "$deb" "$tmp/control"
for script in postinst prerm postrm; do
  [ -x "$tmp/control/$script" ] || fail "no executable $script"
  sh -n "$tmp/control/$script" || fail "$script does not parse"
done
grep -q 'adduser --system --group' "$tmp/control/postinst" || fail "postinst makes no aibod user"
grep -q 'deb-systemd-helper enable aibod.service' "$tmp/control/postinst" ||
  fail "postinst does not enable aibod.service"
expected_conffiles=$package_conffiles
[ "$(sort "$tmp/control/conffiles")" = "$(sort <<<"$expected_conffiles")" ] ||
  fail "conffiles: $(cat "$tmp/control/conffiles")"

# --- file list --------------------------------------------------------------
dpkg-deb -c "$deb" | awk '{print $NF}' | sed 's|^\./|/|' >"$tmp/files"
units=/usr/lib/systemd/system
for f in /usr/bin/aibod /usr/bin/rcode-bridge /usr/bin/aibo-sim /usr/bin/aiboctl \
  /usr/bin/aibo-joy /usr/bin/aibo-dash /usr/bin/aibo-teacher \
  $expected_conffiles \
  $units/aibod.service "$units/rcode-bridge@.service" $units/aibo-dash.service \
  $units/aibo-sim.service \
  /usr/share/bash-completion/completions/aiboctl \
  /usr/share/doc/aibo-learn/README.md /usr/share/doc/aibo-learn/LAB.md \
  /usr/share/doc/aibo-learn/CLIENTS.md \
  /usr/share/doc/aibo-learn/examples/clients.toml \
  /usr/share/doc/aibo-learn/examples/joy-default.toml; do
  grep -qxF "$f" "$tmp/files" || fail "the package lacks $f"
done
# Nothing of the build: no tests, benchmarks, headers or static libraries.
if grep -Eq '_test$|_bench$|\.a$|\.h$|/include/' "$tmp/files"; then
  fail "the package holds build files: $(grep -E '_test$|_bench$|\.a$|\.h$|/include/' "$tmp/files")"
fi

# --- the installed programs, from a scratch root ----------------------------
root="$tmp/root"
dpkg-deb -x "$deb" "$root"
for b in $package_binaries; do
  if readelf -d "$root/usr/bin/$b" | grep -Eq 'RPATH|RUNPATH'; then
    fail "$b keeps a build-tree RPATH"
  fi
done
grep -q '/usr/bin/aibod --config /etc/aibo-learn/aibod.toml' "$root$units/aibod.service" ||
  fail "aibod.service does not run the installed aibod with the installed config"

# aibod with the installed config, its own state dir and port 0; the
# installed config must load.
state="$tmp/state"
mkdir -p "$state"
"$root/usr/bin/aibod" --config "$root/etc/aibo-learn/aibod.toml" --state-dir "$state" \
  --listen 127.0.0.1:0 --port-file "$tmp/aibod.port" --metrics-listen off \
  2>"$tmp/aibod.log" &
pids+=($!)
for _ in $(seq 600); do [ -s "$tmp/aibod.port" ] && break; sleep 0.1; done
[ -s "$tmp/aibod.port" ] || { cat "$tmp/aibod.log" >&2; fail "aibod wrote no port"; }
addr="127.0.0.1:$(cat "$tmp/aibod.port")"
ctl() { AIBO_CLIENTS_CONFIG="$tmp/none.toml" "$root/usr/bin/aiboctl" --addr "$addr" "$@"; }
ctl status >"$tmp/status" || { cat "$tmp/status" "$tmp/aibod.log" >&2; fail "aiboctl status"; }
ctl mode set teach >/dev/null || fail "aiboctl mode set teach"
ctl -o json status | grep -q '"teach"' || fail "aibod is not in teach mode"

# The simulator and the bridge from their installed configs (ports moved to
# free ones by flags, which override the files).
"$root/usr/bin/aibo-sim" --config "$root/etc/aibo-learn/aibo-sim.toml" --port 0 \
  >"$tmp/sim.out" 2>"$tmp/sim.log" &
pids+=($!)
for _ in $(seq 300); do grep -q 'listening on' "$tmp/sim.out" 2>/dev/null && break; sleep 0.1; done
robot=$(sed -n 's/^aibo-sim listening on \([0-9.:]*\).*/\1/p' "$tmp/sim.out")
[ -n "$robot" ] || { cat "$tmp/sim.out" "$tmp/sim.log" >&2; fail "aibo-sim did not listen"; }
"$root/usr/bin/rcode-bridge" --config "$root/etc/aibo-learn/robots/sim.toml" \
  --robot "$robot" --addr "$addr" 2>"$tmp/bridge.log" &
pids+=($!)
linked=no
for _ in $(seq 120); do
  if ctl status 2>/dev/null | grep -Eq '^robot +linked'; then linked=yes; break; fi
  sleep 0.5
done
[ $linked = yes ] || { cat "$tmp/bridge.log" >&2; fail "the installed bridge did not link"; }
grep -q "actions $root/etc/aibo-learn/actions-ers210.toml" "$tmp/bridge.log" ||
  fail "the bridge did not take robots/sim.toml's action map: $(cat "$tmp/bridge.log")"

# The example clients.toml loads.
AIBO_CLIENTS_CONFIG="$root/usr/share/doc/aibo-learn/examples/clients.toml" \
  "$root/usr/bin/aiboctl" config view >"$tmp/contexts" || fail "examples/clients.toml"
grep -q lab "$tmp/contexts" || fail "examples/clients.toml: $(cat "$tmp/contexts")"

# --- systemd-analyze on the installed units ---------------------------------
# In the scratch root the units need what they refer to beyond the package:
# systemd's own units (sysinit.target, ...) and /bin/kill.
cp -n /lib/systemd/system/*.target "$root$units/"
ln -s usr/bin "$root/bin"
cp /bin/kill "$root/usr/bin/kill"
ln -s rcode-bridge@.service "$root$units/rcode-bridge@aibo1.service"
(cd "$root$units" && systemd-analyze verify --man=no --root="$root" aibod.service \
  aibo-dash.service aibo-sim.service rcode-bridge@aibo1.service) >"$tmp/verify" 2>&1 ||
  { cat "$tmp/verify" >&2; fail "systemd-analyze verify"; }
# verify only warns (exit 0) about an unknown key or a bad value: any word is a failure.
[ ! -s "$tmp/verify" ] || { cat "$tmp/verify" >&2; fail "systemd-analyze verify said something"; }
score=$(cd "$root$units" && systemd-analyze security --offline=true --root="$root" \
  aibod.service 2>&1 | sed -n 's/.*Overall exposure level for aibod.service: \([0-9.]*\).*/\1/p')
echo "systemd-analyze security aibod.service: $score"
[ -n "$score" ] || fail "no security score"
awk -v s="$score" 'BEGIN { exit !(s < 3.0) }' || fail "aibod.service scores $score, not below 3.0"

kill -TERM "${pids[@]}"
for pid in "${pids[@]}"; do wait "$pid" || fail "a program exited $? on SIGTERM"; done
pids=()
echo "PASS: $deb"
