# Each bench/<name>_bench.cc is one Google Benchmark program, bench_<name>.
file(GLOB bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc")
foreach(f ${bench_sources})
  get_filename_component(stem ${f} NAME_WE)
  string(REGEX REPLACE "_bench$" "" name ${stem})
  add_executable(bench_${name} ${f})
  target_link_libraries(bench_${name} PRIVATE startrail_simulate startrail_extract startrail_track startrail_correct
    benchmark::benchmark benchmark::benchmark_main)
  target_link_libraries(bench_${name} PRIVATE startrail_attitude)
  target_compile_definitions(bench_${name} PRIVATE STARTRAIL_SHARED_DIR="${STARTRAIL_SHARED_DIR}")
endforeach()
if(TARGET bench_kinematic)  # the kinematic correction model (Ceres)
  target_link_libraries(bench_kinematic PRIVATE startrail_correct)
endif()
# Accuracy over many seeds (a program, not a test): kinematic_experiment [paper|slew|jitter]
add_executable(kinematic_experiment kinematic_experiment.cc)
target_link_libraries(kinematic_experiment PRIVATE startrail_correct startrail_simulate)
# libspng (Debian libspng-dev), if present: bench_lost compares its PNG decoding with libpng's.
find_library(STARTRAIL_SPNG_LIBRARY spng)
# bench_lost times libdeflate's inflate alone too (BM_LostInflateOnly).
if(TARGET bench_lost)
  target_link_libraries(bench_lost PRIVATE PkgConfig::LIBDEFLATE)
endif()
if(STARTRAIL_SPNG_LIBRARY AND TARGET bench_lost)
  target_link_libraries(bench_lost PRIVATE ${STARTRAIL_SPNG_LIBRARY})
  target_compile_definitions(bench_lost PRIVATE STARTRAIL_HAVE_SPNG)
endif()
# bench_image writes its TIFF with libtiff itself (the library loads libtiff only on demand).
# It also encodes PNGs under each row filter with libpng and zlib (image/png_test_util.h).
if(TARGET bench_image)
  target_link_libraries(bench_image PRIVATE TIFF::TIFF PNG::PNG ZLIB::ZLIB)
endif()
# Centroid σ against truth over simulated conditions (a program, not a test)
add_executable(centroid_sigma_experiment centroid_sigma_experiment.cc)
target_link_libraries(centroid_sigma_experiment PRIVATE startrail_extract startrail_simulate)
# Attitude covariance against the real chain's error over many seeds (a program, not a test)
add_executable(attitude_covariance_experiment attitude_covariance_experiment.cc)
target_link_libraries(attitude_covariance_experiment PRIVATE startrail_experiment)
