#!/usr/bin/env bash
# Builds the initramfs for the kernel tier of the V4L2 tests (docs/capture.md, "Kernel tier").
#
#   build_initramfs.sh [--file SRC:DEST]... [--init-extra SNIPPET] KERNEL_ROOT PROBE OUT.gz \
#                      [RUN_ARGS... [--next RUN_ARGS...]...]
#
# KERNEL_ROOT is a Debian linux-image package unpacked with `dpkg -x` (boot/vmlinuz-*,
# lib/modules/<ver>/kernel/drivers/media/...). The image holds a static busybox, the vivid module
# and everything it depends on (each module's .modinfo "depends=", loaded in dependency order),
# PROBE with its shared-library closure (ldd), and an /init that loads the modules, then for each
# run (runs are separated by --next) runs `PROBE --device /dev/video0 RUN_ARGS...`, printing its
# output between `===MESHSTEER-PROBE-BEGIN <run>===` and `===MESHSTEER-PROBE-END <run>===` on the
# console, then sources SNIPPET (a shell fragment) if given, and finally powers the machine off.
# --file copies SRC to DEST in the image (executables with their shared-library closure).
set -euo pipefail
usage() { sed -n '4,15p' "$0" >&2; exit 2; }
files=() extra=""
while [ $# -gt 0 ]; do
  case "$1" in
    --file) files+=("$2"); shift 2 ;;
    --init-extra) extra="$2"; shift 2 ;;
    *) break ;;
  esac
done
if [ $# -lt 3 ]; then usage; fi
kroot="$1"; probe="$2"; out="$3"; shift 3

die() { echo "build_initramfs: $*" >&2; exit 1; }
[ -x "$probe" ] || die "probe $probe is not an executable"
mods_root="$(find "$kroot/lib/modules" -mindepth 1 -maxdepth 1 -type d | sort | tail -n1)"
[ -n "$mods_root" ] || die "no lib/modules/<version> under $kroot"
busybox="$(command -v busybox || true)"
[ -n "$busybox" ] || die "busybox not found (Debian package busybox-static)"

stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
mkdir -p "$stage"/{bin,dev,proc,sys,tmp,lib/modules}

# Copies a file to the same absolute path inside the image, following symlinks.
put() { mkdir -p "$stage$(dirname "$1")"; cp -L "$1" "$stage$1"; }
# Copies an executable's shared-library closure (ldd resolves it transitively, loader included).
put_closure() {
  local lib
  for lib in $(ldd "$1" 2>/dev/null | sed -n 's/.*=> \(\/[^ ]*\) .*/\1/p; s/^[[:space:]]*\(\/[^ ]*\) (0x.*/\1/p'); do
    [ -e "$stage$lib" ] || put "$lib"
  done
}

cp -L "$busybox" "$stage/bin/busybox"
put_closure "$busybox"  # empty for Debian's busybox-static
ln -s busybox "$stage/bin/sh"
cp -L "$probe" "$stage/bin/probe"
put_closure "$probe"
for f in "${files[@]}"; do
  src="${f%%:*}" dst="${f#*:}"
  [ -f "$src" ] || die "--file $src: no such file"
  mkdir -p "$stage$(dirname "$dst")"
  cp -L "$src" "$stage$dst"
  if [ -x "$src" ]; then put_closure "$src"; fi
done
if [ -n "$extra" ]; then cp "$extra" "$stage/init-extra.sh"; fi

# Module files by name, '-' and '_' alike (modinfo writes either; files may be .ko.xz/.zst/.gz).
declare -A ko_path=()
while IFS= read -r f; do
  n="${f##*/}"; n="${n%%.ko*}"; ko_path[${n//-/_}]="$f"
done < <(find "$mods_root/kernel" -name '*.ko*')
ko_file() { printf '%s' "${ko_path[${1//-/_}]:-}"; }
# The module's "depends=" entry of its .modinfo section (NUL-separated strings; no kmod needed).
modinfo_depends() { tr '\0' '\n' < "$1" | sed -n 's/^depends=//p'; }
order=()
declare -A seen=()
add_module() {  # depth-first: dependencies first
  local name="$1" src dst dep
  [ -z "${seen[$name]:-}" ] || return 0
  seen[$name]=1
  src="$(ko_file "$name")"
  if [ -z "$src" ]; then
    # Built into the kernel (modules.builtin) needs no file.
    if grep -qE "/${name//-/[-_]}\.ko$" "$mods_root/modules.builtin" 2>/dev/null; then return 0; fi
    die "module $name not found under $mods_root"
  fi
  dst="$stage/lib/modules/$name.ko"
  case "$src" in
    *.ko.xz) xz -dc "$src" > "$dst" ;;
    *.ko.zst) zstd -qdc "$src" > "$dst" ;;
    *.ko.gz) gzip -dc "$src" > "$dst" ;;
    *) cp "$src" "$dst" ;;
  esac
  local deps
  deps="$(modinfo_depends "$dst" | tr ',' ' ')"
  for dep in $deps; do add_module "$dep"; done
  order+=("$name")
}
add_module vivid
printf '%s\n' "${order[@]}" > "$stage/modules.order"

# One shell block per run; the arguments are quoted here, once, for the generated script.
runs=""
run=1
args_q=""
emit_run() {
  runs+="echo \"===MESHSTEER-PROBE-BEGIN $run===\"
echo \"vm_uptime_before_probe=\$(cut -d' ' -f1 /proc/uptime)\"
timeout ${MESHSTEER_VM_PROBE_TIMEOUT:-30} /bin/probe --device /dev/video0$args_q 2>&1
echo \"probe_exit=\$?\"
echo \"vm_uptime_after_probe=\$(cut -d' ' -f1 /proc/uptime)\"
echo \"===MESHSTEER-PROBE-END $run===\"
"
  run=$((run + 1)); args_q=""
}
for a in "$@"; do
  if [ "$a" = "--next" ]; then emit_run; continue; fi
  args_q+=" '${a//\'/\'\\\'\'}'"
done
emit_run
cat > "$stage/init" <<INIT
#!/bin/sh
/bin/busybox --install -s /bin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
echo "vm: init at uptime \$(cut -d' ' -f1 /proc/uptime) s"
for m in \$(cat /modules.order); do
  insmod /lib/modules/\$m.ko || echo "vm: insmod \$m failed"
done
i=0
while [ ! -e /dev/video0 ] && [ \$i -lt 100 ]; do sleep 0.1; i=\$((i+1)); done
echo "vm: kernel \$(uname -r), modules \$(tr '\n' ' ' < /modules.order)"
$runs
if [ -f /init-extra.sh ]; then . /init-extra.sh; fi
sync
poweroff -f
INIT
chmod +x "$stage/init"

mkdir -p "$(dirname "$out")"
(cd "$stage" && find . -print0 | sort -z | cpio --null -o -H newc --quiet) | gzip -6 > "$out.tmp"
mv "$out.tmp" "$out"
libs="$(find "$stage" -name '*.so*' | wc -l)"
echo "build_initramfs: $out ($(du -k "$out" | cut -f1) KiB): busybox, $(basename "$probe")," \
     "${#files[@]} more files, $libs shared libraries, modules ${order[*]}"
