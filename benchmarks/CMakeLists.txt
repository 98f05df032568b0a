# benchmarks/ — `stacom-bench`: one harness binary with named cases and peers (OpenBLAS, Eigen,
# PyTorch through /usr/bin/python3) measured side by side in the same run.
file(GLOB STACOM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/cases/*.cpp)
if(STACOM_BENCH_SOURCES)
  add_executable(stacom-bench ${STACOM_BENCH_SOURCES})
  target_link_libraries(stacom-bench PRIVATE stacom_engine CLI11::CLI11)
  find_package(BLAS)
  pkg_check_modules(OPENBLAS IMPORTED_TARGET openblas)
  if(OPENBLAS_FOUND)
    target_link_libraries(stacom-bench PRIVATE PkgConfig::OPENBLAS)
    target_compile_definitions(stacom-bench PRIVATE STACOM_HAVE_OPENBLAS=1)
  endif()
  target_compile_definitions(stacom-bench PRIVATE STACOM_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    STACOM_SHARED_DATA_DIR="${STACOM_SHARED_DATA_DIR}")
  # ISA-specific files (e.g. the FMA peak loops) get their instruction set; the rest stays baseline
  # x86-64 and dispatches at run time, as in kernels/.
  stacom_isa_sources(${STACOM_BENCH_SOURCES})
endif()
