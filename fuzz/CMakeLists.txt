# libFuzzer targets, one per reader (opt-in: -DSTARTRAIL_FUZZ=ON with clang++; see ./run fuzz).
# The whole project is then compiled with coverage instrumentation and ASan + UBSan
# (top-level CMakeLists.txt); only the libraries these targets link are built.
set(STARTRAIL_FUZZ_TARGETS fits png tiff jpeg pnm csv scenario ellipsoid_model stellarium
    catalog_text)
set(fuzz_libs_fits startrail_image)
set(fuzz_libs_png startrail_image)
set(fuzz_libs_tiff startrail_image)
set(fuzz_libs_jpeg startrail_image)
set(fuzz_libs_pnm startrail_image)
set(fuzz_libs_csv startrail_core startrail_track)
set(fuzz_libs_scenario startrail_simulate)
set(fuzz_libs_ellipsoid_model startrail_correct)
set(fuzz_libs_stellarium startrail_catalog)
set(fuzz_libs_catalog_text startrail_catalog)

add_custom_target(fuzz_all)
foreach(t ${STARTRAIL_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cc)
  target_include_directories(fuzz_${t} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_${t} PRIVATE ${fuzz_libs_${t}})
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  add_dependencies(fuzz_all fuzz_${t})
endforeach()

# Regenerates fuzz/corpus/ (committed; run by hand after a format change).
add_executable(fuzz_make_corpus make_corpus.cc)
target_link_libraries(fuzz_make_corpus PRIVATE startrail_simulate startrail_correct)
target_link_libraries(fuzz_make_corpus PRIVATE TIFF::TIFF)  # image/test_writers.h writes TIFFs
set_target_properties(fuzz_make_corpus PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
