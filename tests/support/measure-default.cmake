# Measures the default ear into OUT for the control tests (a ctest fixture):
#   cmake -DPINNA=... -DSCRIPT=... -DOUT=... -P measure-default.cmake
# The file is replaced only by a complete measurement, so a failed run leaves
# none behind for the targets to read.
get_filename_component(dir "${OUT}" DIRECTORY)
file(MAKE_DIRECTORY "${dir}")
file(REMOVE "${OUT}")
execute_process(COMMAND "${PINNA}" measure "${SCRIPT}" --json
                OUTPUT_FILE "${OUT}.part" ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  file(REMOVE "${OUT}.part")
  message(FATAL_ERROR "pinna measure ${SCRIPT} failed (${rc}): ${err}")
endif()
file(RENAME "${OUT}.part" "${OUT}")
file(READ "${OUT}" measures)
message(STATUS "default ear: ${measures}")
