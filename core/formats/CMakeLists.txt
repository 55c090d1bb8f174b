# core/formats: marker motion file formats (C3D, TRC, CSV, VHDC, BVH, ASF/AMC), read and write.
meshsteer_add_library(meshsteer_marker_formats
  SRCS
    # -- C3D --
    c3d.cc
    # -- text formats and dispatch --
    text_lines.cc
    trc.cc
    marker_csv.cc
    bvh.cc
    asf_amc.cc
    marker_io.cc
  DEPS meshsteer_core)

# -- C3D tests --
meshsteer_add_test(core_c3d_test SRCS c3d_test.cc DEPS meshsteer_marker_formats)
meshsteer_add_fuzzer(c3d_fuzz SRCS c3d_fuzz.cc DEPS meshsteer_marker_formats)
# -- text format tests --
meshsteer_add_test(core_text_lines_test SRCS text_lines_test.cc DEPS meshsteer_marker_formats)
meshsteer_add_test(core_trc_test SRCS trc_test.cc DEPS meshsteer_marker_formats)
meshsteer_add_test(core_marker_csv_test SRCS marker_csv_test.cc DEPS meshsteer_marker_formats)
meshsteer_add_test(core_bvh_test SRCS bvh_test.cc DEPS meshsteer_marker_formats)
meshsteer_add_test(core_asf_amc_test SRCS asf_amc_test.cc DEPS meshsteer_marker_formats)
meshsteer_add_test(core_marker_io_test SRCS marker_io_test.cc DEPS meshsteer_marker_formats)
meshsteer_add_fuzzer(marker_text_fuzz SRCS marker_text_fuzz.cc DEPS meshsteer_marker_formats)
