include(Catch)

# One Catch2 binary; every test_*.cpp in unit/, physics/, system/ and fuzz/ is part of it. ctest gets one test per
# TEST_CASE: keep , ; [ ] and a leading - out of test names (CMake lists and Catch test specs
# would split or misread them, and ctest would silently run one merged test).
file(GLOB CHUTE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/physics/test_*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/system/test_*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/test_*.cpp)
add_executable(chute_tests support/catch_main.cpp ${CHUTE_TEST_SOURCES})
target_include_directories(chute_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(chute_tests PRIVATE ${CHUTE_WARNINGS} ${CHUTE_MATH})
target_link_libraries(chute_tests PRIVATE chute_core Catch2::Catch2)
target_compile_definitions(chute_tests PRIVATE
  CHUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CHUTE_BINARY="$<TARGET_FILE:chute-sim>"
  CHUTE_PYTHON="/usr/bin/python3")
add_dependencies(chute_tests chute-sim)
catch_discover_tests(chute_tests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} TEST_SPEC "~[slow]")
# The long hard cases (tests/physics/test_slow_hard_cases.cpp, Catch tag [slow], hidden from a plain
# chute_tests run): ctest label `slow`, left out by scripts/test.sh unless --slow is given.
catch_discover_tests(chute_tests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} TEST_SPEC "[slow]"
                     PROPERTIES LABELS slow TIMEOUT 600)

# The work-precision pipeline end to end on a tiny grid (a smoke test: it checks that every
# output is produced and that the split method is stable at the paper's dt; no timing is
# asserted). The full grid is scripts/experiments/work-precision.sh (docs/reports/accuracy.md).
add_test(NAME work_precision_quick
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/analysis/work_precision.py --quick --jobs 1 --fresh
                 --binary $<TARGET_FILE:chute-sim>
                 --out ${CMAKE_CURRENT_BINARY_DIR}/work-precision-quick)
set_tests_properties(work_precision_quick PROPERTIES LABELS smoke TIMEOUT 300)

# The layers of src/ (ARCHITECTURE.md): no include runs from a lower folder up, and each outside
# library is included by its one owner.
add_test(NAME layering COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/unit/layering.py ${PROJECT_SOURCE_DIR}/src)

# scripts/tools/h5same, the one "identical" check of the suite and the docs: a true copy passes,
# and each kind of difference (shape, type, byte order, one bit, a NaN's payload, attributes,
# extra objects, a string against a number) fails it.
add_test(NAME h5same COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_h5same.py)

# The rheology report's fits and its reading of steady, stopped and unsteady runs, on inputs whose
# answers are known (scripts/analysis/rheology.py).
add_test(NAME rheology_analysis COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_rheology_analysis.py)
# The readings table's arithmetic (scripts/analysis/paper_claims.py --readings, readings_report.py)
# and the balance of configs/sweeps/paper-readings.yaml's fractional design.
add_test(NAME readings_analysis COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_readings_analysis.py)

# A Python test that drives the built binary (CHUTE_BIN): SCRIPT WORKDIR [ARGS...], with its labels
# and time-out.
function(chute_python_test name script workdir labels timeout)
  add_test(NAME ${name} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/${script}
                                ${CMAKE_CURRENT_BINARY_DIR}/${workdir} ${ARGN})
  set_tests_properties(${name} PROPERTIES LABELS "${labels}" TIMEOUT ${timeout}
                       ENVIRONMENT "CHUTE_BIN=$<TARGET_FILE:chute-sim>")
endfunction()

# Sweeps (scripts/sweep) end to end with the real chute-sim: the local runner (1 and 2 jobs give
# the same summary, a SIGKILLed task resumed by the next run, bad sweep files refused before any
# run), and `sweep submit` on a real single-node Slurm the test starts and stops (label slurm;
# installs slurm-wlm and munge when missing).
foreach(case jobs sigkill bad_files)
  chute_python_test(sweep_local_${case} system/test_sweep_local.py sweep-local sweep 300 ${case})
endforeach()
# LAMMPS itself (Debian's lmp) reads the lammps-dump export: read_dump of every frame and rerun of
# the whole file give the run's atoms, box, positions and velocities bit for bit.
chute_python_test(lammps_reads_dump system/test_lammps_dump.py lammps-dump export 300)

# scripts/tools/paraview-snapshot without a display (ParaView under Xvfb): label slow, since ParaView
# comes only with `bash scripts/test.sh --slow` (install-deps.sh --paraview).
chute_python_test(paraview_snapshot system/test_paraview_snapshot.py paraview-snapshot slow 600)

# render's picture height follows the typical frame, not the taller starting lattice.
chute_python_test(render_height system/test_render_height.py render-height export 300)

# Every shell command of README.md and docs/guide/*.md runs as the page shows it, in a fresh
# folder per page; a page's markers say which commands are expected to fail, are shortened, or are
# run by a named script instead (tests/docs/test_doc_commands.py).
chute_python_test(doc_commands docs/test_doc_commands.py doc-commands docs 600)

# The sweep tool against an attacker and a careless user (label tools): hostile names through
# xargs and GNU parallel, values holding shell syntax, control characters, damaged files, inputs
# edited mid-sweep, full disks (a tmpfs the test mounts; skipped without root), bad sweep files, and
# the binary's subcommands and scripts/tools/render on files with hostile names.
foreach(case hostile_names hostile_values control_chars damaged changed_inputs full_disk hostile_files bad_inputs)
  chute_python_test(sweep_tools_${case} system/test_sweep_tools.py sweep-tools "tools;sweep" 300 ${case})
endforeach()
chute_python_test(sweep_slurm system/test_sweep_slurm.py sweep-slurm "slurm;tools" 600)
