# MPI scale-out of `pchekov experiment` (OpenMPI from Debian: libopenmpi-dev, openmpi-bin).
# Optional: without MPI the experiment runs in one process and the build is unchanged.
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  message(STATUS "pchekov: MPI found; pchekov experiment splits its cases across mpirun ranks")
  target_link_libraries(pchekov_cli PRIVATE MPI::MPI_CXX)
  # Ipopt's sequential MUMPS (libdmumps_seq, libmumps_common_seq) exports stub MPI_Init,
  # MPI_Comm_rank and MPI_Finalize; when it precedes libmpi among the executable's needed
  # libraries the stubs win and every rank believes it is rank 0. Put libmpi first. (Nothing
  # calls the stubs: MUMPS's own MPI calls are the Fortran ones.)
  target_link_options(pchekov_cli BEFORE PRIVATE "LINKER:--push-state,--no-as-needed"
                      ${MPI_CXX_LIBRARIES} "LINKER:--pop-state")
  target_compile_definitions(pchekov_cli PRIVATE PCHEKOV_WITH_MPI=1)
  if(TARGET pchekov_tests)
    # the experiment test runs mpirun only against a CLI built with MPI
    target_compile_definitions(pchekov_tests PRIVATE PCHEKOV_CLI_WITH_MPI=1)
  endif()
else()
  message(STATUS "pchekov: MPI not found; pchekov experiment runs in one process")
endif()
