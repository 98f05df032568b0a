# kernels/ — Tensor, Arena, the autodiff tape, the op set (forward + backward side by side,
# reference and optimised variants), GEMM micro-kernels with run-time CPU dispatch.
file(GLOB STACOM_KERNEL_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/gemm/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/ops/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/autodiff/*.cpp)
add_library(stacom_kernels STATIC ${STACOM_KERNEL_SOURCES})
target_include_directories(stacom_kernels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stacom_kernels PUBLIC OpenMP::OpenMP_CXX Eigen3::Eigen)

# Instruction-set-specific files are compiled for their ISA only; callers reach them through
# run-time dispatch (kernels/cpu.h), so the library as a whole runs on any x86-64.
stacom_isa_sources(${STACOM_KERNEL_SOURCES})
