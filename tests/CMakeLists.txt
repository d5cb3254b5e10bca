# Three layers (STYLE.md): cmocka unit tests of pure functions, MPI tests of parallel pieces against a
# serial brute-force reference, and whole runs against the exact profile.
set(HBSPH_TEST_RANKS 2)

# hbsph_unit_test(name source): a cmocka test linked to the core library.
function(hbsph_unit_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE hbsph_core PkgConfig::CMOCKA)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS unit TIMEOUT 120)
endfunction()

# hbsph_mpi_test(name source nranks [args...]): an MPI test program run on nranks.
function(hbsph_mpi_test name source nranks)
  if(NOT TARGET ${name}_exe)
    add_executable(${name}_exe ${source})
    target_link_libraries(${name}_exe PRIVATE hbsph_core PkgConfig::CMOCKA)
  endif()
  add_test(NAME ${name} COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${nranks} ${MPIEXEC_PREFLAGS} $<TARGET_FILE:${name}_exe> ${MPIEXEC_POSTFLAGS} ${ARGN})
  set_tests_properties(${name} PROPERTIES LABELS mpi TIMEOUT 300 PROCESSORS ${nranks}
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_btl=self,vader,tcp;OMPI_MCA_btl_vader_single_copy_mechanism=none")
endfunction()

file(GLOB HBSPH_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.c)
foreach(src ${HBSPH_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  hbsph_unit_test(unit_${name} ${src})
endforeach()

include(${CMAKE_CURRENT_SOURCE_DIR}/mpi/tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/runs/tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/study/tests.cmake OPTIONAL)
