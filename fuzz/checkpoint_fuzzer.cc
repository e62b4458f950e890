// libFuzzer target: checkpoint loading (MMST's and the baselines' formats) from arbitrary bytes,
// written to a file as the server and tools read them. A bad file must give an error naming it.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "evaluation/load_predictor.h"
#include "model/checkpoint/archive_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The pickle walk on the raw bytes too: inside a file the CRC-32 check stops most mutations of a
  // pickle before the walk sees them.
  (void)mmst::archive_check::CheckPickle(std::string_view(reinterpret_cast<const char*>(data), size));
  static const std::string path =
      (std::filesystem::temp_directory_path() / ("mmst_fuzz_checkpoint_" + std::to_string(::getpid()) + ".mmst")).string();
  { std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size)); }
  auto loaded = mmst::evaluation::LoadPredictor(path);
  if (loaded.ok() && loaded->predictor->name().empty()) __builtin_trap();
  return 0;
}
