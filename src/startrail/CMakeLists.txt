# One static library per concern (folder); sources and tests are found by name:
#   <area>/*.cc            library sources
#   <area>/*_test.cc       GoogleTest tests, built into test_<area>
# A folder's library links the folders it builds on, listed here once.
function(startrail_area name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB all_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cc")
  set(lib_sources "")
  set(test_sources "")
  foreach(f ${all_sources})
    if(f MATCHES "_test\\.cc$")
      list(APPEND test_sources ${f})
    else()
      list(APPEND lib_sources ${f})
    endif()
  endforeach()
  if(lib_sources)
    add_library(startrail_${name} STATIC ${lib_sources})
    target_include_directories(startrail_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(startrail_${name} PUBLIC ${ARG_DEPS})
  else()  # a folder with headers only (so far)
    add_library(startrail_${name} INTERFACE)
    target_include_directories(startrail_${name} INTERFACE ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(startrail_${name} INTERFACE ${ARG_DEPS})
  endif()
  if(test_sources)
    add_executable(test_${name} ${test_sources})
    target_link_libraries(test_${name} PRIVATE startrail_${name} GTest::gtest GTest::gmock GTest::gtest_main)
    target_compile_definitions(test_${name} PRIVATE
      STARTRAIL_SHARED_DIR="${STARTRAIL_SHARED_DIR}"
      STARTRAIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    gtest_discover_tests(test_${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

startrail_area(core DEPS Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
startrail_area(geometry DEPS startrail_core)
startrail_area(catalog DEPS startrail_geometry)
# cfitsio's headers only: the library is loaded on first use (image/cfitsio_lazy.cc).
add_library(startrail_cfitsio_headers INTERFACE)
target_include_directories(startrail_cfitsio_headers INTERFACE ${CFITSIO_INCLUDE_DIRS})
target_link_libraries(startrail_cfitsio_headers INTERFACE ${CMAKE_DL_LIBS})
# libtiff's headers only, likewise (image/tiff_lazy.cc loads the library by its soname).
if(TIFF_LIBRARY_RELEASE)
  get_filename_component(startrail_tiff_real "${TIFF_LIBRARY_RELEASE}" REALPATH)
else()
  get_filename_component(startrail_tiff_real "${TIFF_LIBRARY}" REALPATH)
endif()
if(NOT startrail_tiff_real MATCHES "/(lib[^/]*\\.so\\.[0-9]+)[^/]*$")
  message(FATAL_ERROR "cannot tell libtiff's soname from ${startrail_tiff_real}")
endif()
set(STARTRAIL_TIFF_SONAME "${CMAKE_MATCH_1}")
add_library(startrail_tiff_headers INTERFACE)
target_include_directories(startrail_tiff_headers INTERFACE ${TIFF_INCLUDE_DIRS})
target_compile_definitions(startrail_tiff_headers INTERFACE STARTRAIL_TIFF_SONAME="${STARTRAIL_TIFF_SONAME}")
target_link_libraries(startrail_tiff_headers INTERFACE ${CMAKE_DL_LIBS})
startrail_area(image DEPS startrail_core startrail_cfitsio_headers startrail_tiff_headers PNG::PNG JPEG::JPEG PkgConfig::LIBDEFLATE)
target_link_libraries(test_image PRIVATE PkgConfig::CFITSIO)  # the tests write FITS variants
target_link_libraries(test_image PRIVATE TIFF::TIFF)  # and TIFFs (image/test_writers.h)
startrail_area(simulate DEPS startrail_catalog startrail_image)
startrail_area(extract DEPS startrail_image)
# The pixel kernels have AVX-512 clones (a target with FMA): no contraction of a*b+c, so
# every CPU computes the same bits.
target_compile_options(startrail_extract PRIVATE -ffp-contract=off)
startrail_area(track DEPS startrail_core startrail_image)
startrail_area(evaluate DEPS startrail_track startrail_correct)
startrail_area(correct DEPS startrail_track)
startrail_area(report DEPS startrail_evaluate startrail_correct startrail_geometry startrail_image)
startrail_area(experiment DEPS startrail_simulate startrail_extract startrail_track startrail_correct startrail_evaluate startrail_attitude)
startrail_area(attitude DEPS startrail_catalog)  # identification + estimation

file(GLOB cli_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc")
add_executable(startrail ${cli_sources})
target_link_libraries(startrail PRIVATE startrail_simulate startrail_extract startrail_track
  startrail_evaluate CLI11::CLI11)
target_link_libraries(startrail PRIVATE startrail_report)
target_link_libraries(startrail PRIVATE startrail_experiment)
target_link_libraries(startrail PRIVATE startrail_correct)
target_link_libraries(startrail PRIVATE startrail_attitude startrail_correct)
set_target_properties(startrail PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# The kinematic correction model (correct/kinematic_model) solves with Ceres; its tests use
# the simulator for truth.
target_link_libraries(startrail_correct PUBLIC startrail_geometry startrail_solver)
target_link_libraries(test_correct PRIVATE startrail_simulate)
target_link_libraries(startrail PRIVATE startrail_correct)
# Non-linear least squares (solver/least_squares.h) on Ceres, which is built into a module,
# libstartrail_ceres.so, loaded on first use: no program links Ceres or its ~18 shared
# libraries (solver/ceres_module.cc finds the module; see least_squares.h for where).
include(GNUInstallDirs)
startrail_area(solver DEPS startrail_core ${CMAKE_DL_LIBS})
add_library(startrail_ceres MODULE solver/ceres/ceres_problem.cc)
target_include_directories(startrail_ceres PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(startrail_ceres PRIVATE Ceres::ceres)
set_target_properties(startrail_ceres PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_options(startrail_ceres PRIVATE -Wl,--exclude-libs,ALL)  # export the entry point only
add_dependencies(startrail_solver startrail_ceres)  # whoever links the solver gets the module
file(RELATIVE_PATH startrail_module_from_bin ${CMAKE_INSTALL_FULL_BINDIR}
  ${CMAKE_INSTALL_FULL_LIBDIR}/startrail)
target_compile_definitions(startrail_solver PRIVATE
  STARTRAIL_MODULE_FROM_EXE_DIR="${startrail_module_from_bin}"
  STARTRAIL_MODULE_BUILD_DIR="${PROJECT_BINARY_DIR}"
  STARTRAIL_MODULE_INSTALL_DIR="${CMAKE_INSTALL_FULL_LIBDIR}/startrail")
install(TARGETS startrail RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS startrail_ceres LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/startrail)
# Unity builds (-DCMAKE_UNITY_BUILD=ON, what `./run test` uses for its sanitizer pass: ~25 %
# less compile CPU) put several of a target's sources in one translation unit. These are
# compiled alone: kinematic_model.cc's stream state holds file-local types, which
# -Wsubobject-linkage rejects in a batch; the others define file-local helpers under the
# same names as a neighbour's (scratch folders, error expectations, timers).
set_source_files_properties(
  correct/kinematic_model.cc correct/kinematic_model_test.cc correct/corrected_point_test.cc
  track/star_trail_test.cc experiment/attitude_comparison.cc
  PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
