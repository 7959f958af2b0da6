cmake_minimum_required(VERSION 3.25)
project(pinna VERSION 0.1.0 LANGUAGES CXX)

option(PINNA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PINNA_STRICT "Treat compiler warnings as errors" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  # The geometry is ~1000x slower at -O0; default to an optimised build.
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Sanitized builds (scripts/sanitize, scripts/fuzz): every target, including
# the tests, gets the same -fsanitize list.
set(PINNA_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")
option(PINNA_FUZZ "Build the libFuzzer target pinna_fuzz (clang only)" OFF)
if(PINNA_SANITIZE)
  add_compile_options(-fsanitize=${PINNA_SANITIZE} -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${PINNA_SANITIZE})
endif()
if(PINNA_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(glm REQUIRED)
find_package(CLI11 REQUIRED)
find_package(CGAL 5.5 REQUIRED)       # CGAL::CGAL
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
include(CGAL_Eigen3_support)          # CGAL::Eigen3_support, needed by PMP::fair
find_package(TinyGLTF REQUIRED)       # TinyGLTF::TinyGLTF, a shared library on Debian
# OpenSubdiv: Debian's CMake package names a libosdCPU.a it does not ship,
# so make an imported target from the shared library.
find_path(OSD_INCLUDE_DIR opensubdiv/far/topologyRefiner.h REQUIRED)
find_library(OSD_CPU_LIBRARY NAMES osdCPU REQUIRED)
add_library(osd_cpu SHARED IMPORTED)
set_target_properties(osd_cpu PROPERTIES IMPORTED_LOCATION "${OSD_CPU_LIBRARY}"
                                         INTERFACE_INCLUDE_DIRECTORIES "${OSD_INCLUDE_DIR}")
find_path(OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
find_library(OSMESA_LIBRARY NAMES OSMesa REQUIRED)
find_library(GL_LIBRARY NAMES GL REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image_write.h REQUIRED)

add_library(pinna_warnings INTERFACE)
# -Wshadow=local is GCC's; clang (the fuzz build) has no such option.
target_compile_options(pinna_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<IF:$<CXX_COMPILER_ID:GNU>,-Wshadow=local,-Wshadow>
                       $<$<BOOL:${PINNA_STRICT}>:-Werror>)

# One static library per pipeline stage; dependencies point downstream.
add_library(pinna_core STATIC src/core/diagnostics.cpp src/core/fault.cpp)
target_include_directories(pinna_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(pinna_core PUBLIC cxx_std_17)
target_link_libraries(pinna_core PUBLIC glm::glm PRIVATE pinna_warnings)
target_compile_definitions(pinna_core PUBLIC PINNA_VERSION="${PROJECT_VERSION}")

add_library(pinna_grammar STATIC src/grammar/lexer.cpp src/grammar/parser.cpp)
target_link_libraries(pinna_grammar PUBLIC pinna_core PRIVATE pinna_warnings)

add_library(pinna_eval STATIC src/eval/eval.cpp)
target_link_libraries(pinna_eval PUBLIC pinna_grammar PRIVATE pinna_warnings)

add_library(pinna_mesh STATIC src/mesh/mesh.cpp)
target_link_libraries(pinna_mesh PUBLIC pinna_core PRIVATE pinna_warnings)

# CGAL is compiled only here, in two translation units, behind include/pinna/kernel.hpp.
add_library(pinna_kernel STATIC src/kernel/cgal_kernel.cpp src/kernel/cgal_blend.cpp)
target_link_libraries(pinna_kernel PUBLIC pinna_mesh PRIVATE CGAL::CGAL CGAL::Eigen3_support pinna_warnings)

add_library(pinna_sweep STATIC src/sweep/sweep.cpp)
target_link_libraries(pinna_sweep PUBLIC pinna_mesh PRIVATE pinna_kernel pinna_warnings)

add_library(pinna_smooth STATIC src/smooth/smooth.cpp)
target_link_libraries(pinna_smooth PUBLIC pinna_mesh PRIVATE osd_cpu pinna_warnings)

add_library(pinna_export STATIC src/export/formats.cpp src/export/tinygltf_impl.cpp)
target_link_libraries(pinna_export PUBLIC pinna_mesh PRIVATE TinyGLTF::TinyGLTF pinna_warnings)

add_library(pinna_render STATIC src/render/render.cpp)
target_include_directories(pinna_render PRIVATE ${OSMESA_INCLUDE_DIR} ${STB_INCLUDE_DIR})
target_link_libraries(pinna_render PUBLIC pinna_mesh PRIVATE ${OSMESA_LIBRARY} ${GL_LIBRARY} pinna_warnings)

add_library(pinna_build STATIC src/build/build.cpp)
target_link_libraries(pinna_build PUBLIC pinna_eval pinna_sweep pinna_export PRIVATE pinna_kernel pinna_smooth
                      pinna_warnings)

find_package(nlohmann_json 3 REQUIRED)
# CIPIC measures: the population and measuring a built surface.
add_library(pinna_measure STATIC src/measure/measure.cpp src/sample/population.cpp)
target_link_libraries(pinna_measure PUBLIC pinna_mesh PRIVATE pinna_kernel Eigen3::Eigen pinna_warnings)

add_library(pinna_sample STATIC src/sample/sample.cpp src/sample/fit.cpp)
target_link_libraries(pinna_sample PUBLIC pinna_build pinna_measure PRIVATE nlohmann_json::nlohmann_json Eigen3::Eigen
                      pinna_warnings)

add_executable(pinna src/cli/main.cpp)
target_link_libraries(pinna PRIVATE pinna_build pinna_sample pinna_measure pinna_render CLI11::CLI11 pinna_warnings)

if(PINNA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# The libFuzzer target over the front end (scripts/fuzz builds and runs it).
if(PINNA_FUZZ)
  add_executable(pinna_fuzz tests/fuzz/fuzz_frontend.cpp)
  target_link_libraries(pinna_fuzz PRIVATE pinna_eval pinna_sweep)
  target_link_options(pinna_fuzz PRIVATE -fsanitize=fuzzer)
endif()

# Benchmarks (bench/run builds and runs them; not part of the tests).
option(PINNA_BUILD_BENCH "Build the Google Benchmark programs in bench/" OFF)
if(PINNA_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(pinna_bench bench/pinna_bench.cpp)
  target_link_libraries(pinna_bench PRIVATE pinna_build pinna_kernel pinna_smooth benchmark::benchmark pinna_warnings)
  target_compile_definitions(pinna_bench PRIVATE PINNA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
