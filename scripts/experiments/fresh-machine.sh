#!/usr/bin/env bash
# Times one of the README's set-up commands on a fresh Debian 12 root: debootstrap (minbase) into
# a folder, a clean clone of this repository's HEAD inside it, the command run in a chroot (as root;
# the root's /proc, /sys and /dev are the host's, bound recursively). The README's set-up times
# come from it.
#   sudo bash scripts/experiments/fresh-machine.sh DIR quickstart   # bash scripts/quickstart.sh
#   sudo bash scripts/experiments/fresh-machine.sh DIR test         # bash scripts/test.sh
# DIR must not exist; it is left in place (with DIR.log, the command's output) for a look.
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: fresh-machine.sh DIR quickstart|test" >&2; exit 1; }
root=$1
case "$2" in
  quickstart) command="bash scripts/quickstart.sh" ;;
  test) command="bash scripts/test.sh" ;;
  *) echo "fresh-machine.sh: '$2' is not valid; valid: quickstart, test" >&2; exit 1 ;;
esac
[ ! -e "$root" ] || { echo "fresh-machine.sh: $root exists; give a new folder" >&2; exit 1; }
repo=$(cd "$(dirname "$0")/../.." && pwd)
command -v debootstrap >/dev/null || apt-get install -y -qq debootstrap
debootstrap --variant=minbase bookworm "$root" http://deb.debian.org/debian > "$root.debootstrap.log" 2>&1
cp /etc/resolv.conf "$root/etc/resolv.conf"
git clone -q "$repo" "$root/root/chute-sim"
for fs in proc sys dev; do mount --rbind "/$fs" "$root/$fs"; mount --make-rslave "$root/$fs"; done
start=$(date +%s)
set +e
chroot "$root" /bin/bash -c "cd /root/chute-sim && $command" > "$root.log" 2>&1
code=$?
set -e
end=$(date +%s)
for fs in dev sys proc; do umount -R "$root/$fs"; done
echo "fresh-machine: '$command' exited $code after $((end - start)) s on a fresh Debian 12 root (log: $root.log)"
exit $code
