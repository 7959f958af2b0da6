find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(pinna_tests
  unit/lexer_test.cpp
  unit/parser_test.cpp
  unit/eval_test.cpp
  unit/bad_scripts_test.cpp
  unit/docs_test.cpp
  unit/cli_test.cpp
  unit/sweep_test.cpp
  unit/export_test.cpp
  unit/join_test.cpp
  unit/reliability_test.cpp
  unit/fuzz_regression_test.cpp
  unit/sample_test.cpp
  unit/measure_test.cpp
  unit/control_test.cpp)
target_link_libraries(pinna_tests PRIVATE pinna_build pinna_sample pinna_measure pinna_render pinna_kernel pinna_smooth GTest::gtest_main pinna_warnings)
target_compile_definitions(pinna_tests PRIVATE
  PINNA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PINNA_EXE="$<TARGET_FILE:pinna>"
  PINNA_BUILD_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(pinna_tests pinna)
# Every control target holds the measures it does not ask to the default
# ear's (and the cavum asked past its ceiling is held wider than the
# default's): a fixture measures the default ear once per ctest run instead
# of once per target. Under the sanitizers the targets are skipped, so it is not
# run there.
set(control_properties)
if(NOT PINNA_SANITIZE)
  set(default_measures "${PROJECT_BINARY_DIR}/test-out/default-ear-measures.json")
  add_test(NAME Control.DefaultEarMeasured
    COMMAND ${CMAKE_COMMAND} -DPINNA=$<TARGET_FILE:pinna> -DSCRIPT=${PROJECT_SOURCE_DIR}/models/ear.ear
            -DOUT=${default_measures} -P ${CMAKE_CURRENT_SOURCE_DIR}/support/measure-default.cmake)
  set_tests_properties(Control.DefaultEarMeasured PROPERTIES FIXTURES_SETUP default_ear_measures TIMEOUT 600)
  set(control_properties PROPERTIES FIXTURES_REQUIRED default_ear_measures
      ENVIRONMENT "PINNA_DEFAULT_MEASURES=${default_measures}")
endif()
# The tests that read the fixture's measures, and the rest without it.
set(default_measure_tests
    "Targets/Control.*:Control.TheDefaultEarMeasuresItsParams:Control.ACavumPastItsCeilingIsTheWidestTheEarCanMake")
gtest_discover_tests(pinna_tests TEST_FILTER "-${default_measure_tests}" DISCOVERY_TIMEOUT 60)
gtest_discover_tests(pinna_tests TEST_FILTER "${default_measure_tests}" DISCOVERY_TIMEOUT 60
  ${control_properties})

# The CIPIC subject table: 70 fitted ten-measure builds, about a minute each,
# under the label "cipic" so the suite above runs without it (scripts/test
# leaves it out; `ctest -L cipic` runs it). Its data check runs with the rest.
add_executable(pinna_cipic_tests unit/cipic_test.cpp)
target_link_libraries(pinna_cipic_tests PRIVATE pinna_sample GTest::gtest_main pinna_warnings)
target_compile_definitions(pinna_cipic_tests PRIVATE
  PINNA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PINNA_EXE="$<TARGET_FILE:pinna>"
  PINNA_BUILD_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(pinna_cipic_tests pinna)
gtest_discover_tests(pinna_cipic_tests TEST_FILTER "CipicTable.*" DISCOVERY_TIMEOUT 60)
gtest_discover_tests(pinna_cipic_tests TEST_FILTER "Table/CipicSubject.*" DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS cipic TIMEOUT 1200)
