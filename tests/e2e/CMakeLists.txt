# End-to-end tests: each tests/e2e/*.sh runs the built CLI on small data.
# Called as: script <path-to-startrail> <scratch-dir> <shared-dir>
file(GLOB e2e_scripts CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.sh")
# The scripts' `python3` (JSON and CSV checks, standard library only) is Debian's, a package
# `./run deps` installs, when it is there: a version manager's shim first in PATH (pyenv's)
# costs 0.2 s per call, against 0.02 s, and the scripts call it about 40 times a pass.
set(e2e_environment "")
if(EXISTS /usr/bin/python3)
  set(e2e_environment "PATH=/usr/bin:$ENV{PATH}")
endif()
foreach(s ${e2e_scripts})
  get_filename_component(name ${s} NAME_WE)
  add_test(NAME e2e_${name}
    COMMAND bash ${s} $<TARGET_FILE:startrail> ${CMAKE_CURRENT_BINARY_DIR}/${name}.scratch ${STARTRAIL_SHARED_DIR})
  set_tests_properties(e2e_${name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
    ENVIRONMENT "${e2e_environment}")
endforeach()
