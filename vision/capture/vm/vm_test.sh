#!/usr/bin/env bash
# Kernel tier of the V4L2 tests (docs/capture.md, "Kernel tier (qemu + vivid)"): boots Debian's own
# kernel under qemu (TCG, no KVM) with the vivid virtual video driver, runs the V4L2 probe against
# the real /dev/video0 and checks what it reports.
#
#   vm_test.sh --probe PATH [--loop-tool PATH --loop-frames PATH] [--vm-dir DIR] [--work DIR]
#
# With --loop-tool (meshsteer_vivid_loop, run in the VM) and --loop-frames
# (meshsteer_vivid_loop_frames, run here) a rendered AprilTag frame also goes through vivid's
# output -> capture loop and the tags are detected in what comes back.
#
# DIR holds Debian's linux-image package unpacked by `.ci/setup` (fetch_vm_kernel); when set,
# $MESHSTEER_VM_DIR wins over --vm-dir; default ~/.cache/meshsteer-vm. Exits 77 (ctest: skipped) when qemu, busybox, cpio
# or the kernel are missing, 1 when the kernel's answers are wrong, 0 when they are right.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
probe="" loop_tool="" loop_frames="" vm_dir="${MESHSTEER_VM_DIR:-$HOME/.cache/meshsteer-vm}" work=""
while [ $# -gt 0 ]; do
  case "$1" in
    --probe) probe="$2"; shift 2 ;;
    --vm-dir) vm_dir="${MESHSTEER_VM_DIR:-$2}"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --loop-tool) loop_tool="$2"; shift 2 ;;
    --loop-frames) loop_frames="$2"; shift 2 ;;
    *) sed -n '6,14p' "$0" >&2; exit 2 ;;
  esac
done
[ -n "$probe" ] || { sed -n '6,14p' "$0" >&2; exit 2; }
if [ "${loop_tool:+1}" != "${loop_frames:+1}" ]; then
  echo "vm_test: --loop-tool and --loop-frames go together" >&2; exit 2
fi
work="${work:-$(mktemp -d)}"
mkdir -p "$work"

skip() {
  echo "SKIP: $* (the kernel tier needs what \`bash .ci/setup test\` sets up: qemu-system-x86," \
       "busybox-static and cpio installed, Debian's kernel unpacked into \$MESHSTEER_VM_DIR or" \
       "~/.cache/meshsteer-vm)"
  exit 77
}
for tool in qemu-system-x86_64 busybox cpio gzip; do
  command -v "$tool" >/dev/null || skip "$tool not installed"
done
kroot=""
if [ -d "$vm_dir/current/boot" ]; then kroot="$vm_dir/current"
else kroot="$(ls -d "$vm_dir"/linux-image-*/ 2>/dev/null | sort -V | tail -n1 || true)"; fi
vmlinuz="$(ls "${kroot%/}"/boot/vmlinuz-* 2>/dev/null | head -n1 || true)"
[ -n "$kroot" ] && [ -n "$vmlinuz" ] || skip "no unpacked Debian kernel in $vm_dir"
kroot="$(readlink -f "$kroot")"
[ -x "$probe" ] || { echo "FAIL: probe $probe is not an executable"; exit 1; }

# The probe runs: 1 asks for a size and rate vivid's webcam input offers, which must come back
# exactly; 2 asks for a size and rate it does not offer, which the kernel must adjust to ones the
# device enumerates; 3 asks for MJPG, which vivid does not offer at all. Then the marker loop.
frames=30
t0="${EPOCHREALTIME/./}"
loop_args=()
if [ -n "$loop_tool" ]; then
  "$loop_frames" render "$work/marker.yuyv"
  loop_args=(--file "$loop_tool:/bin/vivid_loop" --file "$work/marker.yuyv:/marker.yuyv"
             --init-extra "$here/loop_init.sh")
fi
"$here/build_initramfs.sh" "${loop_args[@]}" "$kroot" "$probe" "$work/initrd.gz" \
  --format YUYV --size 640x360 --rate 30 --frames "$frames" \
  --next --format YUYV --size 1000x700 --rate 30 --frames 5 \
  --next --format MJPG --size 640x480 --frames 5
"$here/boot_vm.sh" "$vmlinuz" "$work/initrd.gz" "$work/console.log" | tee "$work/boot.txt" || {
  echo "FAIL: the VM did not finish; last console lines:"; tail -n 30 "$work/console.log"; exit 1; }

failures=0
fail() { echo "FAIL: run $run: $*"; failures=$((failures + 1)); }
# block RUN: the probe's output for one run, without the host timestamps.
block() {
  sed -e 's/^[0-9.]* //' "$work/console.log" |
    sed -n "/===MESHSTEER-PROBE-BEGIN $1===/,/===MESHSTEER-PROBE-END $1===/p"
}
get() { grep -m1 "^$1=" <<< "$report" | cut -d= -f2- || true; }
# awk_ok EXPR VAR=VALUE...: true when the awk expression holds for the given numbers.
awk_ok() { local e="$1"; shift; awk "${@/#/-v}" "BEGIN { exit !($e) }" </dev/null; }
# offers SIZE RATE: the probe's enumeration lists SIZE for YUYV and, if RATE is given, RATE for it.
offers() {
  local sizes
  sizes="$(get format.YUYV | cut -d';' -f2- | tr ' ' '\n' | grep "^$1@" || true)"
  [ -n "$sizes" ] || return 1
  [ -z "${2:-}" ] || tr '@/' '\n\n' <<< "$sizes" | tail -n +2 | awk -v r="$2" '$1 + 0 > r - 0.001 && $1 + 0 < r + 0.001 { f = 1 } END { exit !f }'
}
expect() {  # KEY VALUE
  [ "$(get "$1")" = "$2" ] || fail "$1 is '$(get "$1")', expected '$2'"
}
# Frames: the probe ran, vivid answered, every frame arrived, was whole and stamped by the kernel
# with strictly increasing CLOCK_MONOTONIC times inside the probe's run on the guest's clock.
# vivid stamps a buffer with its frame's nominal end (V4L2_BUF_FLAG_TSTAMP_SRC_EOF: start of the
# frame + 0.9 period, on a fixed schedule from STREAMON) and hands it over at the frame's start,
# so a timestamp may lie up to one frame period after the moment it was dequeued.
check_stream() {  # FRAMES
  expect probe_exit 0
  expect result ok
  expect driver vivid
  expect frames_received "$1"
  expect timestamps_monotonic yes
  expect timestamp_type monotonic
  expect error_flag_frames 0
  expect empty_frames 0
  expect yuyv_wrong_size_frames 0
  [[ "$(get dropped_by_sequence_gap)" =~ ^[0-9]+$ ]] || fail "no dropped-frame count"
  local min_dt before after first last period
  min_dt="$(get interval_min_s)"
  period="$(awk -v r="$(get negotiated_rate)" 'BEGIN { print (r > 0 ? 1 / r : 1) }')"
  awk_ok 'd > 0' "d=${min_dt:-0}" || fail "timestamps not strictly increasing (smallest interval '$min_dt' s)"
  before="$(get vm_uptime_before_probe)"; after="$(get vm_uptime_after_probe)"
  first="$(sed -n 's/^frame\.0=.* timestamp:\([0-9.]*\).*/\1/p' <<< "$report")"
  last="$(sed -n "s/^frame\.$(( $1 - 1 ))=.* timestamp:\([0-9.]*\).*/\1/p" <<< "$report")"
  awk_ok 'f >= b - 0.05 && l > f && l <= a + p + 0.05' "f=${first:-0}" "l=${last:-0}" "b=$before" \
      "a=$after" "p=$period" ||
    fail "frame timestamps $first..$last s are not inside the probe's run ($before..$after s of" \
         "guest uptime, plus one frame period $period s)"
}
for run in 1 2 3; do
  report="$(block $run)"
  echo "--- run $run report"
  printf '%s\n' "$report" | sed '1d;$d' | grep -v '^format\.'
  if ! grep -q "===MESHSTEER-PROBE-END $run===" <<< "$report"; then
    fail "no complete report on the console"; continue
  fi
  case $run in
    1)
      check_stream "$frames"
      offers 640x360 30 || fail "vivid's enumeration does not list 640x360 at 30 frames/s"
      expect negotiated_format YUYV
      expect negotiated_size 640x360
      rate="$(get negotiated_rate)"; measured="$(get measured_rate)"
      awk_ok 'r > 29.999 && r < 30.001' "r=${rate:-0}" || fail "negotiated rate '$rate', asked for 30"
      # The kernel paces the frames: the timestamps give about the negotiated rate, never more
      # (TCG on a loaded machine makes vivid drop frames, hence the low bound).
      awk_ok 'm > 10 && m < 36' "m=${measured:-0}" || fail "timestamps give $measured frames/s, negotiated 30"
      ;;
    2)
      check_stream 5
      expect negotiated_format YUYV
      size="$(get negotiated_size)"; rate="$(get negotiated_rate)"
      # vivid's webcam input has discrete sizes and rates only: the kernel must adjust both to ones
      # it enumerates (1280x720 offers at most 12.5 frames/s).
      [ "$size" != 1000x700 ] || fail "the kernel accepted 1000x700, which vivid does not enumerate"
      if offers "$size" "$rate"; then
        echo "run 2: 1000x700 at 30 frames/s adjusted by the kernel to $size at $rate frames/s"
      else
        fail "negotiated $size at $rate frames/s is not in the device's enumeration"
      fi
      awk_ok 'r < 29.999' "r=${rate:-0}" || fail "negotiated rate $rate for $size, which vivid does not offer"
      ;;
    3)
      expect probe_exit 1
      expect result error
      grep -q '^error=.*does not offer pixel format MJPG' <<< "$report" || fail "no 'does not offer pixel format MJPG' error"
      ;;
  esac
done
if [ -n "$loop_tool" ]; then
  run=loop
  report="$(sed -e 's/^[0-9.]* //' "$work/console.log" | sed -n '/===MESHSTEER-LOOP-BEGIN===/,/===MESHSTEER-LOOP-END===/p')"
  echo "--- marker loop report (vivid HDMI output -> HDMI capture)"
  printf '%s\n' "$report" | sed '1d;$d'
  if ! grep -q "===MESHSTEER-LOOP-END===" <<< "$report"; then
    fail "no complete report on the console"
  else
    expect loop_exit 0
    expect loop_result ok
    expect loop_frames_received 10
    # loop_result=ok: at least half the frames hold exactly the Y plane sent (the others, if any,
    # vivid's test pattern: the output queue ran dry on a loaded machine).
    [[ "$(get loop_frames_identical)" =~ ^([5-9]|10)$ ]] || fail "only '$(get loop_frames_identical)' of 10 frames came back as sent"
    expect loop_timestamps_monotonic yes
    expect loop_timestamp_type monotonic
    rm -f "$work/looped.y"
    sed -e 's/^[0-9.]* //' "$work/console.log" |
      sed -n '/===MESHSTEER-LOOP-FRAME-BEGIN===/,/===MESHSTEER-LOOP-FRAME-END===/{/===/d;p}' |
      base64 -d 2>/dev/null | gzip -dc > "$work/looped.y" 2>/dev/null || true
    report="$("$loop_frames" check "$work/looped.y" || true)"
    echo "--- markers detected in the looped frame ($(du -k "$work/looped.y" | cut -f1) KiB Y plane)"
    printf '%s\n' "$report"
    expect marker_result ok
  fi
fi
total="$(( (${EPOCHREALTIME/./} - t0) / 10000 ))"
printf -- '--- kernel tier: %s, initramfs %s KiB, %s s to /init, %s s in qemu, %d.%02d s in all\n' \
  "$(basename "${kroot%/}")" "$(du -k "$work/initrd.gz" | cut -f1)" \
  "$(grep boot_seconds "$work/boot.txt" | cut -d= -f2)" "$(grep qemu_seconds "$work/boot.txt" | cut -d= -f2)" \
  $((total / 100)) $((total % 100))
if [ "$failures" -ne 0 ]; then
  echo "FAIL: $failures check(s) failed; console log: $work/console.log"
  exit 1
fi
echo "PASS: vivid on Debian's kernel answered as expected"
