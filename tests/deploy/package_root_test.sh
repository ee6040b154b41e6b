#!/usr/bin/env bash
# The Debian package installed for real, the way a lab installs it: into a
# minimal Debian 12 root made by mmdebstrap, with `apt-get install ./DEB` in
# that root, so apt resolves the package's Depends from the mirror (had
# dpkg-shlibdeps missed a library, ldd would say "not found") and dpkg runs
# its maintainer scripts. Then:
#   - the postinst's aibod system user and group, the conffiles as dpkg knows
#     them, the units and their enablement, every binary's libraries;
#   - the programs run as the units would, chrooted: aibod as user aibod with
#     the installed config, its socket in /run/aibod; aibo-sim and the bridge
#     as nobody, the bridge in group aibod; aiboctl over the socket as a
#     member of group aibod (a user outside it is refused). In a network
#     namespace of their own, so the configs' fixed ports are free;
#   - systemd for real: the root booted by systemd-nspawn, systemd its PID 1:
#     aibod.service enabled by the postinst and so started at boot
#     (Type=notify: active means READY=1 came), aibo-sim.service with
#     rcode-bridge@sim linked, aibo-dash.service, aiboctl over
#     /run/aibod/aibod.sock, a clean systemctl stop;
#   - the maintainer scripts' life cycle, in the booted root where it booted
#     (so their systemctl calls act), else chrooted: reinstall, an upgrade
#     that keeps the admin's edited conffile (--force-confold), remove,
#     install again, remove, purge.
#
# Usage: package_root_test.sh SOURCE_DIR BUILD_DIR
# The .deb as package_test.sh gets it (AIBO_PACKAGE_DEB, or built in
# BUILD-deb: package_deb.sh). The minimal root is made once and kept as a
# tarball in AIBO_DEBIAN_ROOT_CACHE (default ~/.cache/aibo-learn/debian-root;
# not in the source tree), beside the .debs apt fetched, so a second run
# downloads only what changed on the mirror. AIBO_DEBIAN_MIRROR and
# AIBO_DEBIAN_SECURITY_MIRROR name the mirrors (default deb.debian.org).
# AIBO_PACKAGE_ROOT_SYSTEMD: auto (default: the systemd part runs where
# systemd-nspawn is installed and boots, and says so where it does not), 1
# (it must run), 0 (left out).
# Exits 77 (ctest's skip) and says why when it cannot run here: not root, no
# mmdebstrap, unshare or ip, or no mirror.
set -Eeuo pipefail
# A command that fails outside a check stops the test, saying which (in the
# test's own shell: a failure inside $(...) is the caller's to judge).
trap '[ "$BASHPID" != $$ ] || echo "FAIL: line $LINENO: $BASH_COMMAND" >&2' ERR
src=$1
build=$2
phase=${3:-}
skip() {
  echo "SKIP: $*"
  exit 77
}
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
mirror=${AIBO_DEBIAN_MIRROR:-http://deb.debian.org/debian}
security=${AIBO_DEBIAN_SECURITY_MIRROR:-http://deb.debian.org/debian-security}
cache=${AIBO_DEBIAN_ROOT_CACHE:-${XDG_CACHE_HOME:-${HOME:-/root}/.cache}/aibo-learn/debian-root}
# What the cached root holds: Debian's essential packages, apt, and systemd
# (a lab PC has it; with it the postinst enables aibod.service, and the root
# can boot). A change here makes a new tarball.
base_packages=systemd,systemd-sysv
base_tar="$cache/bookworm-apt-${base_packages//,/-}.tar"
units=/usr/lib/systemd/system
. "$src/tests/deploy/package_deb.sh"
conffiles=$package_conffiles
binaries=$package_binaries

# Checks what this machine lacks, gets the package and the base root, then
# runs the rest in a mount namespace of its own, so the root's /proc goes
# with it whatever happens.
prepare() {
  [ "$(id -u)" = 0 ] || skip "needs root (mmdebstrap, chroot, mounts, dpkg in the root): run ctest as root"
  local tool
  for tool in mmdebstrap unshare chroot ip flock; do
    command -v $tool >/dev/null ||
      skip "no $tool here (apt-get install mmdebstrap util-linux iproute2)"
  done
  mkdir -p "$cache/archives"
  case "$(cd "$cache" && pwd -P)/" in
  "$(cd "$src" && pwd -P)"/*) fail "AIBO_DEBIAN_ROOT_CACHE=$cache is inside the source tree" ;;
  esac
  local tmp
  tmp=$(mktemp -d "${TMPDIR:-/tmp}/aibo-package-root-prepare.XXXXXX")
  trap 'rm -rf "$tmp"' EXIT
  timeout 60 /usr/lib/apt/apt-helper download-file "$mirror/dists/bookworm/InRelease" \
    "$tmp/InRelease" >"$tmp/probe.log" 2>&1 ||
    skip "the Debian mirror $mirror is not reachable: $(grep -m1 '^E:' "$tmp/probe.log" || tail -1 "$tmp/probe.log")"

  local deb
  deb=$(package_deb "$src" "$build" "$tmp/package.log") || fail "no package to test"
  [ -f "$deb" ] || fail "no file at $deb"

  (
    flock 9
    if [ ! -s "$base_tar" ]; then
      echo "making the Debian 12 root $base_tar (once)"
      local start=$SECONDS
      nice mmdebstrap --variant=apt --format=tar --include="$base_packages" \
        --skip=cleanup/apt/lists \
        bookworm "${base_tar%.tar}.new.tar" "deb $mirror bookworm main" \
        "deb $security bookworm-security main" >"$tmp/mmdebstrap.log" 2>&1 ||
        { tail -20 "$tmp/mmdebstrap.log" >&2; fail "mmdebstrap failed"; }
      mv "${base_tar%.tar}.new.tar" "$base_tar"
      echo "mmdebstrap: $((SECONDS - start)) s, $(du -h "$base_tar" | cut -f1)"
    fi
  ) 9>"$cache/lock"
  rm -rf "$tmp"
  trap - EXIT
  # The lock again for the whole run: two runs would share the cached .debs.
  exec flock "$cache/lock" unshare --mount --propagation private \
    "$BASH" "$0" "$src" "$build" --in-namespace "$deb"
}

in_root() { chroot "$root" "$@"; }
# Runs CMD... chrooted as USER, with USER's groups and no capabilities, in
# place of the calling shell: call it in a subshell, `(as USER CMD...)`, so
# that `(as ...) &` leaves the program's own pid in $! for kill.
as() {
  local user=$1
  shift
  exec chroot "$root" setpriv --reuid="$user" --regid="$(in_root id -g "$user")" \
    --init-groups --inh-caps=-all "$@"
}
# apt-get in the root: chrooted, or in the booted root once systemd runs it
# ($target), where the maintainer scripts start and stop units for real. The
# .debs are in /var/tmp: nspawn mounts a tmpfs on /tmp.
target=in_root
apt_in_root() {
  echo "== apt-get $*" >>"$tmp/apt.log"
  "$target" env DEBIAN_FRONTEND=noninteractive apt-get -q -y "$@" >>"$tmp/apt.log" 2>&1 ||
    { tail -30 "$tmp/apt.log" >&2; fail "apt-get $*"; }
}
# A dpkg-query field of the package; empty once dpkg no longer knows it.
pkg_field() { in_root dpkg-query -W -f="\${$1}" aibo-learn 2>/dev/null || true; }
# Polls COMMAND... every half second up to 60 s.
eventually() {
  local _
  for _ in $(seq 120); do
    if "$@" >/dev/null 2>&1; then return 0; fi
    sleep 0.5
  done
  return 1
}
linked() { ("$@" aiboctl status) 2>/dev/null | grep -Eq '^robot +linked'; }
user_aibod() { in_root getent passwd aibod; }

install_and_check() {
  mkdir "$root"
  tar -C "$root" -xf "$base_tar"
  cp /etc/resolv.conf "$root/etc/resolv.conf"
  mount -t proc proc "$root/proc"
  cp "$cache/archives/"*.deb "$root/var/cache/apt/archives/" 2>/dev/null || true
  cp "$deb" "$root/var/tmp/"
  local start=$SECONDS
  apt_in_root update
  apt_in_root install "/var/tmp/$(basename "$deb")"
  echo "apt-get install ./$(basename "$deb") with its Depends: $((SECONDS - start)) s"
  cp -n "$root/var/cache/apt/archives/"*.deb "$cache/archives/" 2>/dev/null || true
  [ "$(pkg_field db:Status-Status)" = installed ] ||
    fail "aibo-learn is not installed: $(pkg_field Status)"

  # The postinst's user and group: a system uid (adduser --system takes it
  # from FIRST_SYSTEM_UID..LAST_SYSTEM_UID, 100..999), no login, the home the
  # postinst names, primary group aibod.
  local entry uid gid home shell
  entry=$(user_aibod) || fail "the postinst made no user aibod"
  IFS=: read -r _ _ uid gid _ home shell <<<"$entry"
  [ "$(in_root getent group aibod | cut -d: -f3)" = "$gid" ] ||
    fail "aibod's primary group is not a group aibod: gid $gid"
  ((uid >= 100 && uid < 1000)) || fail "aibod's uid $uid is not a system uid"
  [ "$shell" = /usr/sbin/nologin ] || fail "aibod's shell is $shell"
  [ "$home" = /var/lib/aibod ] || fail "aibod's home is $home"
  echo "user aibod: uid $uid, gid $gid, home $home, shell $shell"

  # dpkg knows the configs as conffiles (each name is followed by its md5sum).
  [ "$(pkg_field Conffiles | awk 'NF {print $1}' | sort)" = "$(sort <<<"$conffiles")" ] ||
    fail "dpkg's conffiles: $(pkg_field Conffiles)"
  local f
  for f in $conffiles; do [ -f "$root$f" ] || fail "no $f"; done

  # The units where systemd looks; aibod.service enabled by the postinst
  # (deb-systemd-helper), the others left to the admin.
  local unit
  for unit in aibod.service rcode-bridge@.service aibo-dash.service aibo-sim.service; do
    [ -f "$root$units/$unit" ] || fail "no $units/$unit"
  done
  [ "$(in_root systemctl is-enabled aibod.service)" = enabled ] ||
    fail "aibod.service is $(in_root systemctl is-enabled aibod.service)"
  [ "$(in_root systemctl is-enabled aibo-sim.service || true)" = disabled ] ||
    fail "the package enabled aibo-sim.service"

  # Every binary's libraries resolve from the Depends apt installed, and it runs.
  local b
  for b in $binaries; do
    in_root ldd "/usr/bin/$b" >"$tmp/ldd" 2>&1 || fail "ldd /usr/bin/$b: $(cat "$tmp/ldd")"
    if grep -q 'not found' "$tmp/ldd"; then
      fail "/usr/bin/$b needs libraries the package does not depend on: $(grep 'not found' "$tmp/ldd")"
    fi
    in_root "/usr/bin/$b" --help >"$tmp/help" 2>&1 ||
      fail "/usr/bin/$b --help: $(head -5 "$tmp/help")"
  done
}

# In the network namespace; aibod with aibod.service's user, umask, state and
# runtime directories (made as systemd makes them); the simulator and the
# bridge as nobody, the bridge in group aibod (the units' DynamicUser and
# SupplementaryGroups=aibod).
run_as_units() {
  pids=()
  trap 'for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done' EXIT
  ip link set lo up
  (umask 0077 && RUNTIME_DIRECTORY=/run/aibod && export RUNTIME_DIRECTORY &&
    as aibod /usr/bin/aibod --config /etc/aibo-learn/aibod.toml --state-dir /var/lib/aibod) \
    2>"$tmp/aibod.log" &
  pids+=($!)
  eventually test -S "$root/run/aibod/aibod.sock" ||
    { cat "$tmp/aibod.log" >&2; fail "aibod made no socket /run/aibod/aibod.sock"; }
  local mode
  mode=$(in_root stat -c '%a %U %G' /run/aibod/aibod.sock)
  [ "$mode" = "660 aibod aibod" ] || fail "the socket is $mode, not 660 aibod aibod"
  # No address given: aiboctl tries /run/aibod/aibod.sock first.
  (as labuser aiboctl status) >"$tmp/status" 2>&1 ||
    { cat "$tmp/status" "$tmp/aibod.log" >&2; fail "aiboctl status as a member of group aibod"; }
  (as labuser aiboctl health) >"$tmp/health" 2>&1 || fail "aiboctl health: $(cat "$tmp/health")"
  grep -q SERVING "$tmp/health" || fail "aiboctl health: $(cat "$tmp/health")"
  if (as visitor aiboctl --addr unix:/run/aibod/aibod.sock status) >"$tmp/visitor" 2>&1; then
    fail "a user outside group aibod reached aibod"
  fi
  echo "a user outside group aibod is told: $(head -1 "$tmp/visitor")"

  (as nobody aibo-sim --config /etc/aibo-learn/aibo-sim.toml --control-listen 127.0.0.1:21003) \
    >"$tmp/sim.out" 2>"$tmp/sim.log" &
  pids+=($!)
  eventually grep -q 'listening on 127.0.0.1:21002' "$tmp/sim.out" ||
    { cat "$tmp/sim.out" "$tmp/sim.log" >&2; fail "aibo-sim did not listen on its config's port"; }
  (exec chroot "$root" setpriv --reuid=nobody --regid=nogroup --groups=aibod --inh-caps=-all \
    rcode-bridge --config /etc/aibo-learn/robots/sim.toml) 2>"$tmp/bridge.log" &
  pids+=($!)
  eventually linked as labuser ||
    { cat "$tmp/bridge.log" >&2; fail "the bridge did not link over the socket"; }
  kill -TERM "${pids[@]}"
  local pid
  for pid in "${pids[@]}"; do wait "$pid" || fail "a program exited $? on SIGTERM"; done
  pids=()
  [ -n "$(ls -A "$root/var/lib/aibod")" ] || fail "aibod left nothing in /var/lib/aibod"
  echo "as the units would: aibod, aibo-sim, rcode-bridge@sim linked, aiboctl over the socket"
}

run_chrooted() {
  in_root install -d -o aibod -g aibod -m 0700 /var/lib/aibod
  in_root install -d -o aibod -g aibod -m 0750 /run/aibod
  in_root adduser --quiet --disabled-password --gecos "" labuser
  in_root adduser --quiet labuser aibod
  in_root adduser --quiet --disabled-password --gecos "" visitor
  unshare --net "$BASH" "$0" "$src" "$build" --run-as-units "$tmp" ||
    fail "the programs as the units run them"
  rm -rf "${root:?}/run/aibod" "$root/var/lib/aibod"
}

# systemd as PID 1 of the root (systemd-nspawn, no machined to register with,
# loopback only), commands in it through nsenter.
in_systemd() { nsenter --target "$leader" --mount --uts --ipc --net --pid -- "$@"; }
unit_prop() { in_systemd systemctl show -P "$2" "$1"; }
unit_is() { [ "$(unit_prop "$1" ActiveState)" = "$2" ]; }
boot_with_systemd() {
  local want=${AIBO_PACKAGE_ROOT_SYSTEMD:-auto}
  not_run() {
    [ "$want" = 1 ] && fail "$*"
    echo "NOT RUN: the systemd part: $*"
  }
  [ "$want" != 0 ] || { echo "NOT RUN: the systemd part (AIBO_PACKAGE_ROOT_SYSTEMD=0)"; return 0; }
  command -v systemd-nspawn >/dev/null ||
    { not_run "no systemd-nspawn (apt-get install systemd-container)"; return 0; }
  umount "$root/proc"
  local start=$SECONDS
  systemd-nspawn --quiet --boot --directory="$root" --register=no --keep-unit \
    --private-network --console=passive --machine="aibo-pkg-$$" >"$tmp/boot.log" 2>&1 &
  nspawn_pid=$!
  leader=
  local _
  for _ in $(seq 120); do
    # nspawn's child is the container's PID 1 once it has exec'd systemd.
    leader=$(ps -o pid= --ppid "$nspawn_pid" | head -1 | tr -d ' ') || true
    [ -n "$leader" ] && [ "$(cat "/proc/$leader/comm" 2>/dev/null)" = systemd ] && break
    leader=
    sleep 0.5
  done
  # Until the boot is over; systemctl cannot connect before systemd listens.
  local state=
  if [ -n "$leader" ]; then
    for _ in $(seq 360); do
      state=$(in_systemd systemctl is-system-running 2>&1) || true
      case "$state" in running | degraded | stopping | offline) break ;; esac
      sleep 0.5
    done
  fi
  case "$state" in
  running | degraded) ;;
  *)
    not_run "systemd did not boot in systemd-nspawn here (state '$state'): $(tail -5 "$tmp/boot.log")"
    stop_systemd
    return 0
    ;;
  esac
  echo "systemd booted the root in $((SECONDS - start)) s: $state"
  [ "$state" = running ] || in_systemd systemctl --failed --no-legend

  # Enabled by the postinst, so started at boot; a Type=notify unit is
  # active only once READY=1 came.
  [ "$(unit_prop aibod.service Type)" = notify ] || fail "aibod.service is not Type=notify"
  eventually unit_is aibod.service active ||
    { in_systemd journalctl -u aibod --no-pager | tail -20 >&2; fail "aibod.service is not active"; }
  local pid
  pid=$(unit_prop aibod.service MainPID)
  [ "$(in_systemd stat -c %U "/proc/$pid")" = aibod ] || fail "aibod.service's aibod is not user aibod"
  local mode
  mode=$(in_systemd stat -c '%a %U %G' /run/aibod/aibod.sock) || fail "no /run/aibod/aibod.sock"
  [ "$mode" = "660 aibod aibod" ] || fail "aibod.service's socket is $mode"
  in_systemd setpriv --reuid=labuser --regid=labuser --init-groups --inh-caps=-all \
    aiboctl status >"$tmp/status" 2>&1 ||
    fail "aiboctl status over aibod.service's socket: $(cat "$tmp/status")"
  # The running unit's exposure, as systemd itself scores it (package_test.sh
  # checks the offline score).
  echo "systemd-analyze security aibod.service in the booted root:" \
    "$(in_systemd systemd-analyze security aibod.service 2>&1 | grep -o 'Overall exposure level.*')"

  in_systemd systemctl start aibo-sim.service aibo-dash.service ||
    { in_systemd journalctl --no-pager | tail -20 >&2; fail "systemctl start aibo-sim aibo-dash"; }
  eventually linked in_systemd || {
    in_systemd journalctl -u rcode-bridge@sim -u aibo-sim --no-pager | tail -20 >&2
    fail "rcode-bridge@sim did not link"
  }
  local unit
  for unit in aibo-sim.service rcode-bridge@sim.service aibo-dash.service; do
    [ "$(unit_prop $unit ActiveState)" = active ] || fail "$unit is $(unit_prop $unit ActiveState)"
  done
  # aibo-dash listens on 127.0.0.1:8080 (port 1F90, state 0A: LISTEN).
  eventually in_systemd grep -q '0100007F:1F90 00000000:0000 0A' /proc/net/tcp ||
    fail "aibo-dash.service does not listen on 127.0.0.1:8080"

  in_systemd systemctl stop aibo-dash.service aibo-sim.service rcode-bridge@sim.service aibod.service
  for unit in aibod.service aibo-sim.service rcode-bridge@sim.service aibo-dash.service; do
    [ "$(unit_prop $unit ActiveState)" = inactive ] || fail "$unit did not stop"
  done
  [ "$(unit_prop aibod.service Result)" = success ] ||
    fail "aibod.service stopped with $(unit_prop aibod.service Result)"
  echo "systemd: aibod.service started at boot and ready, aibo-sim, rcode-bridge@sim linked, aibo-dash; all stopped cleanly"
  target=in_systemd
}
# Whether PID runs (our child that exited stays a zombie until waited for).
running() {
  local stat
  stat=$(ps -o stat= -p "$1") || return 1
  [[ $stat != Z* ]]
}
# nspawn halts the container on a first SIGTERM, kills it on a second.
kill_nspawn() {
  local _
  kill -TERM "$nspawn_pid" 2>/dev/null || true
  for _ in $(seq 60); do
    running "$nspawn_pid" || break
    sleep 0.5
  done
  kill -TERM "$nspawn_pid" 2>/dev/null || true
  wait "$nspawn_pid" 2>/dev/null || true
  nspawn_pid=
}
# Powers the booted root off (or stops nspawn) and gives the root its /proc
# again.
stop_systemd() {
  [ -n "$nspawn_pid" ] || return 0
  in_systemd systemctl poweroff >/dev/null 2>&1 || true
  local _
  for _ in $(seq 120); do
    running "$nspawn_pid" || break
    sleep 0.5
  done
  kill_nspawn
  target=in_root
  mount -t proc proc "$root/proc"
}

# The package again as an upgrade: version VERSION+1 whose aibod.toml changed.
upgraded_deb() {
  local dir="$tmp/upgrade"
  dpkg-deb -R "$deb" "$dir"
  sed -i "s/^Version: .*/Version: $(pkg_field Version)+1/" "$dir/DEBIAN/control"
  echo "# a line new in the upgrade" >>"$dir/etc/aibo-learn/aibod.toml"
  if [ -f "$dir/DEBIAN/md5sums" ]; then
    (cd "$dir" && sed -i "s|^[0-9a-f]*  etc/aibo-learn/aibod.toml$|$(md5sum etc/aibo-learn/aibod.toml)|" \
      DEBIAN/md5sums)
  fi
  dpkg-deb -b "$dir" "$root/var/tmp/aibo-learn-upgrade.deb" >/dev/null
}

life_cycle() {
  local before
  before=$(user_aibod)
  # Reinstall: the postinst again with the user there; under systemd it
  # restarts aibod.service (here stopped, so it starts it).
  apt_in_root install --reinstall "/var/tmp/$(basename "$deb")"
  [ "$(user_aibod)" = "$before" ] || fail "a reinstall changed user aibod: $(user_aibod)"
  if [ $target = in_systemd ]; then
    eventually unit_is aibod.service active ||
      fail "the reinstall's postinst did not (re)start aibod.service"
  fi

  # An admin's edit survives a reinstall and an upgrade whose own copy of the
  # file changed (--force-confold: keep it, without asking).
  local conf="$root/etc/aibo-learn/aibod.toml"
  echo "# edited by the lab" >>"$conf"
  apt_in_root install --reinstall "/var/tmp/$(basename "$deb")"
  grep -q '^# edited by the lab' "$conf" || fail "a reinstall lost the admin's aibod.toml"
  upgraded_deb
  local pid=
  [ $target = in_root ] || pid=$(unit_prop aibod.service MainPID)
  apt_in_root -o Dpkg::Options::=--force-confold install /var/tmp/aibo-learn-upgrade.deb
  [ "$(pkg_field Version)" = "$(dpkg-deb -f "$root/var/tmp/aibo-learn-upgrade.deb" Version)" ] ||
    fail "the upgrade is not installed: $(pkg_field Version)"
  grep -q '^# edited by the lab' "$conf" || fail "the upgrade lost the admin's aibod.toml"
  if grep -q 'new in the upgrade' "$conf"; then fail "the upgrade replaced the admin's aibod.toml"; fi
  grep -q 'new in the upgrade' "$conf.dpkg-dist" || fail "no aibod.toml.dpkg-dist with the upgrade's"
  [ "$(user_aibod)" = "$before" ] || fail "the upgrade changed user aibod"
  if [ $target = in_systemd ]; then
    eventually unit_is aibod.service active ||
      fail "aibod.service is not active after the upgrade"
    [ "$(unit_prop aibod.service MainPID)" != "$pid" ] ||
      fail "the upgrade's postinst did not restart aibod.service"
    # The prerm must stop the bridge and the simulator on remove. Enabled by
    # the admin, not by the package: what a purge leaves of that is printed.
    in_systemd systemctl enable --now aibo-sim.service >/dev/null 2>&1 ||
      fail "systemctl enable --now aibo-sim.service"
    eventually linked in_systemd || fail "rcode-bridge@sim did not link after the upgrade"
  fi
  echo "reinstall and upgrade: user aibod kept, the admin's aibod.toml kept, the new one in aibod.toml.dpkg-dist"

  # Remove: the programs go, the configs, the user and the store stay, and
  # aibod.service is masked.
  in_root install -d -o aibod -g aibod -m 0700 /var/lib/aibod
  echo learnt >"$root/var/lib/aibod/store"
  apt_in_root remove aibo-learn
  [ "$(pkg_field db:Status-Status)" = config-files ] ||
    fail "after remove the package is '$(pkg_field Status)'"
  local b
  for b in $binaries; do [ ! -e "$root/usr/bin/$b" ] || fail "remove left /usr/bin/$b"; done
  [ ! -e "$root$units/aibod.service" ] || fail "remove left aibod.service"
  local f
  for f in $conffiles; do [ -f "$root$f" ] || fail "remove took the conffile $f"; done
  grep -q '^# edited by the lab' "$conf" || fail "remove lost the admin's aibod.toml"
  [ "$(user_aibod)" = "$before" ] || fail "remove took user aibod"
  [ -f "$root/var/lib/aibod/store" ] || fail "remove took /var/lib/aibod"
  [ "$(readlink "$root/etc/systemd/system/aibod.service")" = /dev/null ] ||
    fail "remove did not mask aibod.service"
  if [ $target = in_systemd ]; then
    local unit
    for unit in aibod.service aibo-sim.service rcode-bridge@sim.service; do
      [ "$(unit_prop $unit ActiveState)" = inactive ] || fail "remove left $unit $(unit_prop $unit ActiveState)"
    done
    [ "$(unit_prop aibod.service Result)" = success ] ||
      fail "the prerm's stop of aibod.service: $(unit_prop aibod.service Result)"
  fi
  echo "remove: programs and units gone; conffiles, user aibod and /var/lib/aibod kept; aibod.service masked"

  # Installed again after a remove: the mask goes, aibod.service is enabled
  # and runs again, with the admin's config; then removed once more.
  apt_in_root -o Dpkg::Options::=--force-confold install /var/tmp/aibo-learn-upgrade.deb
  [ ! -L "$root/etc/systemd/system/aibod.service" ] || fail "a reinstall left aibod.service masked"
  [ "$(in_root systemctl is-enabled aibod.service)" = enabled ] ||
    fail "after remove and install aibod.service is $(in_root systemctl is-enabled aibod.service)"
  local running=""
  if [ $target = in_systemd ]; then
    eventually unit_is aibod.service active || fail "after remove and install aibod.service is not active"
    running=" and running"
  fi
  grep -q '^# edited by the lab' "$conf" || fail "remove and install lost the admin's aibod.toml"
  apt_in_root remove aibo-learn
  echo "installed again after the remove: aibod.service unmasked, enabled$running; the admin's aibod.toml kept"

  # Purge: the configs and the package's unit records go; the user and the
  # store stay (Debian's way: files may still be theirs, the store is the
  # lab's).
  apt_in_root purge aibo-learn
  [ -z "$(pkg_field db:Status-Status)" ] || [ "$(pkg_field db:Status-Status)" = not-installed ] ||
    fail "after purge the package is '$(pkg_field Status)'"
  [ ! -e "$root/etc/aibo-learn" ] ||
    fail "purge left /etc/aibo-learn: $(find "$root/etc/aibo-learn" | sed "s|^$root||")"
  [ ! -L "$root/etc/systemd/system/aibod.service" ] || fail "purge left aibod.service masked"
  [ ! -L "$root/etc/systemd/system/multi-user.target.wants/aibod.service" ] ||
    fail "purge left aibod.service enabled"
  [ "$(user_aibod)" = "$before" ] || fail "purge took user aibod"
  [ -f "$root/var/lib/aibod/store" ] || fail "purge took /var/lib/aibod"
  echo "purge: conffiles, /etc/aibo-learn and the unit records gone; user aibod and /var/lib/aibod kept"
  echo "left in /etc/systemd/system after the purge:" \
    "$(cd "$root/etc/systemd/system" && find . -name 'aibo*' -o -name 'rcode-bridge*' | sort | tr '\n' ' ')"
  [ $target = in_root ] || echo "the life cycle ran under systemd: the postinst (re)started aibod.service, the prerm stopped the units"
}

case "$phase" in
"") prepare ;;
--in-namespace)
  deb=$4
  tmp=$(mktemp -d "${TMPDIR:-/tmp}/aibo-package-root-test.XXXXXX")
  root="$tmp/root"
  nspawn_pid=
  cleanup() {
    [ -z "$nspawn_pid" ] || kill_nspawn
    umount "$root/proc" 2>/dev/null || true
    rm -rf --one-file-system "$tmp"
  }
  trap cleanup EXIT
  install_and_check
  run_chrooted
  boot_with_systemd
  life_cycle
  stop_systemd
  echo "PASS: $deb"
  ;;
--run-as-units)
  tmp=$4
  root="$tmp/root"
  run_as_units
  ;;
*) fail "unknown phase $phase" ;;
esac
