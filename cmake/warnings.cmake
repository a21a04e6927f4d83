# Project-wide warning and sanitizer flags, applied through the ne_flags interface target.
add_library(ne_flags INTERFACE)
target_compile_options(ne_flags INTERFACE -Wall -Wextra -Wno-unused-parameter)
if(NE_SANITIZE)
  target_compile_options(ne_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(ne_flags INTERFACE -fsanitize=address,undefined)
endif()
