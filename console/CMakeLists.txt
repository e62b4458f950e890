# mmst_console: what the command-line programs show on the terminal (header-only).
add_library(mmst_console INTERFACE)
target_include_directories(mmst_console INTERFACE ${PROJECT_SOURCE_DIR})
add_library(mmst::console ALIAS mmst_console)
