# Warnings for our own targets only (third-party headers come in as SYSTEM includes).
add_library(mmst_warnings INTERFACE)
target_compile_options(mmst_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local
  -Wnon-virtual-dtor -Wno-unused-parameter
  # GCC 12 false positive inside nlohmann/json's iterators.
  -Wno-maybe-uninitialized)
add_library(mmst::warnings ALIAS mmst_warnings)
