#!/usr/bin/env bash
# Boots a kernel + initramfs under qemu-system-x86_64 (TCG, no KVM) and writes the console log
# with host timestamps (docs/capture.md, "Kernel tier").
#
#   boot_vm.sh VMLINUZ INITRD.gz CONSOLE_LOG
#
# Each console line is written as "<seconds since qemu started> <line>". Prints boot_seconds (to the
# initramfs /init's first line) and qemu_seconds (to power-off); exits 1 when qemu times out
# (MESHSTEER_VM_TIMEOUT seconds, default 120) or fails. MESHSTEER_VM_ACCEL picks the accelerator
# (default tcg: the same on every machine).
set -euo pipefail
if [ $# -ne 3 ]; then sed -n '5,11p' "$0" >&2; exit 2; fi
kernel="$1"; initrd="$2"; log="$3"
limit="${MESHSTEER_VM_TIMEOUT:-120}"

start_us="${EPOCHREALTIME/./}"
since() {  # sets $t to the seconds since qemu started, two decimals (no subshell: cheap per line)
  local us=$(( ${EPOCHREALTIME/./} - start_us ))
  printf -v t '%d.%02d' $((us / 1000000)) $((us % 1000000 / 10000))
}
stamp() {  # prefixes each line with the host time since start; the console uses CR LF
  local line t
  while IFS= read -r line || [ -n "$line" ]; do since; printf '%s %s\n' "$t" "${line%$'\r'}"; done
}
set +e
timeout --kill-after=5 "$limit" qemu-system-x86_64 \
  -accel "${MESHSTEER_VM_ACCEL:-tcg}" -m 1024 -smp 2 -nographic -no-reboot -nic none \
  -kernel "$kernel" -initrd "$initrd" -append "console=ttyS0 quiet panic=-1" \
  < /dev/null 2>&1 | stamp > "$log"
rc=${PIPESTATUS[0]}
set -e
since; total="$t"
boot="$(sed -n 's/^\([0-9.]*\) .*vm: init at uptime.*/\1/p' "$log" | head -n1)"
printf 'boot_seconds=%s\nqemu_seconds=%s\n' "${boot:-none}" "$total"
if [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then
  echo "boot_vm: qemu did not power off within ${limit}s (MESHSTEER_VM_TIMEOUT); console log: $log" >&2
  exit 1
elif [ "$rc" -ne 0 ]; then
  echo "boot_vm: qemu-system-x86_64 exited with $rc; console log: $log" >&2
  exit 1
fi
