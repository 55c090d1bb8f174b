# Kernel tier of the V4L2 tests (docs/capture.md, "Kernel tier (qemu + vivid)"): Debian's own
# kernel under qemu (no KVM) with the vivid driver; meshsteer_v4l2_probe runs against the real
# /dev/video0 in a busybox initramfs, and a rendered AprilTag frame goes through vivid's output ->
# capture loop and is detected on the host. Skipped (exit 77) without qemu, busybox or the kernel,
# which `bash .ci/setup test` installs and unpacks.
if(NOT MESHSTEER_BUILD_TESTS OR NOT TARGET meshsteer_v4l2_probe)
  return()
endif()
if(DEFINED ENV{MESHSTEER_VM_DIR})
  set(_vm_dir_default "$ENV{MESHSTEER_VM_DIR}")
else()
  set(_vm_dir_default "$ENV{HOME}/.cache/meshsteer-vm")
endif()
set(MESHSTEER_VM_DIR "${_vm_dir_default}" CACHE PATH
    "Debian's linux-image package unpacked by .ci/setup (the qemu + vivid test skips without it)")

# In the VM: vivid's output -> capture loop, captured through meshsteer_v4l2 (closure: libc only).
find_package(Threads REQUIRED)
meshsteer_add_executable(meshsteer_vivid_loop SRCS vivid_loop.cc
                         DEPS meshsteer_v4l2 Threads::Threads)
target_link_options(meshsteer_vivid_loop PRIVATE -static-libstdc++ -static-libgcc)
# On the host: renders the marker frame and detects the tags in what came back.
meshsteer_add_executable(meshsteer_vivid_loop_frames SRCS vivid_loop_frames.cc
                         DEPS meshsteer_render meshsteer_detect)

add_test(NAME capture_v4l2_vm_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vm_test.sh
                 --probe $<TARGET_FILE:meshsteer_v4l2_probe>
                 --loop-tool $<TARGET_FILE:meshsteer_vivid_loop>
                 --loop-frames $<TARGET_FILE:meshsteer_vivid_loop_frames>
                 --vm-dir ${MESHSTEER_VM_DIR}
                 --work ${CMAKE_CURRENT_BINARY_DIR}/capture_v4l2_vm_test)
# PROCESSORS 2: qemu runs two emulated CPUs; the test runs alone, so the frame pacing it checks
# holds.
set_tests_properties(capture_v4l2_vm_test PROPERTIES LABELS "vm" TIMEOUT 600 SKIP_RETURN_CODE 77
                     PROCESSORS 2)
