cmake_minimum_required(VERSION 3.20)
project(chute-sim VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# All from Debian 12's packages (see README): nothing vendored, nothing downloaded.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Catch2 2 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)  # gcc's libgomp; threads for the pair forces (--threads)

set(CHUTE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
# Nothing reads errno after a math call or tests floating-point exception flags. Saying so lets
# sqrt be one instruction (not a call-guarded branch) and lets the compiler turn the selects of
# the hot loops into vector blends. Neither flag changes any result.
set(CHUTE_MATH -fno-math-errno -fno-trapping-math)
# The pair loop and the per-disc pass are written to vectorise; built for the machine it runs on
# (AVX2 / AVX-512 where there is one) they do, several discs per instruction. Turn it off for a
# binary that must run on other x86-64 machines (docs/reports/performance.md has both speeds). Fused
# multiply-adds stay off: with them the results would depend on the machine and on which loop
# the compiler vectorised; without, SIMD and scalar code round alike, so a native build and a
# generic one give the same bits.
option(CHUTE_NATIVE "Build for this machine's instruction set (-march=native)" ON)
list(APPEND CHUTE_MATH -ffp-contract=off)
if(CHUTE_NATIVE)
  list(APPEND CHUTE_MATH -march=native)
endif()

configure_file(src/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.hpp @ONLY)

# The library in layers, one folder each (ARCHITECTURE.md): a folder includes only from its own
# layer and those before it in this list, which tests/unit/layering.py checks. Each outside
# library is owned by one folder: yaml-cpp by src/scene, HDF5 by src/io, CLI11 by src/app.
file(GLOB CHUTE_CORE_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/src/core/*.cpp ${PROJECT_SOURCE_DIR}/src/scene/*.cpp ${PROJECT_SOURCE_DIR}/src/io/*.cpp ${PROJECT_SOURCE_DIR}/src/setup/*.cpp
  ${PROJECT_SOURCE_DIR}/src/kernel/*.cpp ${PROJECT_SOURCE_DIR}/src/observe/*.cpp ${PROJECT_SOURCE_DIR}/src/run/*.cpp)
add_library(chute_core STATIC ${CHUTE_CORE_SOURCES})
target_include_directories(chute_core PUBLIC src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_options(chute_core PRIVATE ${CHUTE_WARNINGS} ${CHUTE_MATH})
target_link_libraries(chute_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE yaml-cpp ${HDF5_C_LIBRARIES})
target_include_directories(chute_core PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(chute_core PRIVATE ${HDF5_C_DEFINITIONS})

add_executable(chute-sim src/app/main.cpp)
target_compile_options(chute-sim PRIVATE ${CHUTE_WARNINGS} ${CHUTE_MATH})
target_link_libraries(chute-sim PRIVATE chute_core CLI11::CLI11)

enable_testing()
add_subdirectory(tests)

# Fuzzing the scene loader (tests/fuzz/, scripts/tools/fuzz.sh): off by default, needs clang.
option(CHUTE_FUZZ "Build the libFuzzer harness in tests/fuzz/ (clang only)" OFF)
if(CHUTE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
