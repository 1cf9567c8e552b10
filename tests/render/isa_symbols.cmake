# Checks the vector loops' objects for code that could run on a processor without their
# instruction set (src/render/isa_namespace.h says why): every weak function in loops_avx2 and
# loops_avx512 must be in that object's own namespace (lf::detail::isa_avx2 or isa_avx512), and
# neither may have static initialisation, which runs at start-up on every processor. Weak data
# holds no instructions and is allowed (with exceptions enabled and sanitizers, for instance,
# DW.ref.__gxx_personality_v0: the unwinder's pointer to the personality routine, the same in
# every object).
#   cmake -DNM=nm -DOBJECTS="a.o|b.o|..." -P isa_symbols.cmake
string(REPLACE "|" ";" objects "${OBJECTS}")
set(checked 0)
foreach(object IN LISTS objects)
  get_filename_component(name "${object}" NAME)
  if(NOT name MATCHES "^loops_(avx2|avx512)\\.cpp\\.o(bj)?$")
    continue()
  endif()
  set(isa "${CMAKE_MATCH_1}")
  math(EXPR checked "${checked} + 1")
  execute_process(COMMAND "${NM}" --defined-only "${object}"
                  OUTPUT_VARIABLE raw RESULT_VARIABLE status)
  execute_process(COMMAND "${NM}" -C --defined-only "${object}" OUTPUT_VARIABLE demangled)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "${NM} failed on ${object}")
  endif()
  # nm's type letter W is a weak function (V and u are weak and unique data).
  string(REGEX MATCHALL "[^\n]* W [^\n]*" weak "${demangled}")
  set(foreign 0)
  set(weak_count 0)
  foreach(line IN LISTS weak)
    math(EXPR weak_count "${weak_count} + 1")
    if(NOT line MATCHES "lf::detail::isa_${isa}::")
      message(SEND_ERROR "${name}: weak symbol outside lf::detail::isa_${isa}: ${line}")
      math(EXPR foreign "${foreign} + 1")
    endif()
  endforeach()
  if(raw MATCHES "_GLOBAL__sub_I")
    message(SEND_ERROR "${name}: has static initialisation, which would run on every processor")
  endif()
  message(STATUS "${name}: ${weak_count} weak functions, ${foreign} outside lf::detail::isa_${isa}")
endforeach()
if(NOT checked EQUAL 2)
  message(FATAL_ERROR
          "expected the objects of loops_avx2.cpp and loops_avx512.cpp, found ${checked}")
endif()
