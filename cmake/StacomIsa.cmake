# cmake/StacomIsa.cmake — compile flags of the instruction-set-specific sources. A file named *_avx512.cpp or
# *_avx2.cpp is compiled for that ISA only (kernels/cpu.h: Isa::Avx512, Isa::Avx2); every other file, the
# *_generic.cpp variants included, stays baseline x86-64. Callers reach the ISA files through run-time dispatch,
# so the binaries still run on any x86-64.

# PREFETCHW (-mprfchw) is part of the AVX-512 set: every AVX-512 CPU has it (gemm_avx512.cpp's C prefetch).
set(STACOM_ISA_FLAGS_AVX512 -mavx512f -mavx512bw -mavx512dq -mavx512vl -mavx2 -mfma -mf16c -mprfchw)
set(STACOM_ISA_FLAGS_AVX2 -mavx2 -mfma -mf16c)

# stacom_isa_sources(<source>...): gives each *_avx512.cpp / *_avx2.cpp among the sources its ISA's flags.
# Source properties are per directory: call it from the CMakeLists.txt that adds the sources to a target.
function(stacom_isa_sources)
  foreach(src IN LISTS ARGN)
    if(src MATCHES "_avx512\\.cpp$")
      set_property(SOURCE ${src} APPEND PROPERTY COMPILE_OPTIONS ${STACOM_ISA_FLAGS_AVX512})
    elseif(src MATCHES "_avx2\\.cpp$")
      set_property(SOURCE ${src} APPEND PROPERTY COMPILE_OPTIONS ${STACOM_ISA_FLAGS_AVX2})
    endif()
  endforeach()
endfunction()
