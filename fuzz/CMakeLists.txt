# libFuzzer targets for the readers (opt-in: -DSTARTRAIL_FUZZ=ON with clang, e.g.
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DSTARTRAIL_FUZZ=ON).
# Every library is then built with -fsanitize=fuzzer-no-link,address,undefined (top-level
# CMakeLists.txt). Each target runs as a test for a bounded few seconds from its corpus in
# fuzz/corpus/<target>/; new inputs it finds go to the build folder, not the repository.
set(STARTRAIL_FUZZ_SECONDS 5 CACHE STRING "Seconds each fuzz target runs in ctest")
file(GLOB fuzz_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cc")
foreach(src ${fuzz_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE startrail_simulate startrail_catalog startrail_image
    startrail_core)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set(found ${CMAKE_CURRENT_BINARY_DIR}/${name}.found)
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
      bash -c "mkdir -p '${found}' && exec $<TARGET_FILE:${name}> -max_total_time=${STARTRAIL_FUZZ_SECONDS} -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 '${found}' '${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}'")
  set_tests_properties(${name} PROPERTIES TIMEOUT 120 LABELS fuzz)
endforeach()
