# Warning and sanitizer flags for project targets only. Third-party headers
# come in through imported targets, whose include directories CMake marks
# SYSTEM, so -Werror never fires on them.

function(fieldsense_target_flags target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
      -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
      -Wimplicit-fallthrough)
    if(FIELDSENSE_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      # GCC 12's -Wmaybe-uninitialized fires on libstdc++ internals
      # (std::function in <regex>) once ASan instruments them; a known false
      # positive, and the dev build keeps the warning.
      target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
    endif()
    if(FIELDSENSE_WERROR)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
  endif()
endfunction()

# Sanitizers apply to everything we compile and link (tests included).
if(FIELDSENSE_SANITIZE)
  set(_fs_san -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  add_compile_options(${_fs_san})
  add_link_options(${_fs_san})
endif()
