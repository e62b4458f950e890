#include "sources/file_io.h"

#include <zlib.h>

#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"

namespace mmst::sources {

absl::StatusOr<std::string> ReadMaybeGzipped(const std::string& path) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) return absl::NotFoundError(absl::StrCat("cannot open '", path, "'"));
  unsigned char magic[2] = {0, 0};
  probe.read(reinterpret_cast<char*>(magic), 2);
  const bool gzipped = probe.gcount() == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
  if (!gzipped) {
    probe.clear();
    probe.seekg(0);
    std::stringstream buffer;
    buffer << probe.rdbuf();
    return buffer.str();
  }
  gzFile gz = gzopen(path.c_str(), "rb");
  if (!gz) return absl::NotFoundError(absl::StrCat("cannot open '", path, "'"));
  std::string out;
  char chunk[1 << 16];
  int n;
  while ((n = gzread(gz, chunk, sizeof(chunk))) > 0) out.append(chunk, static_cast<size_t>(n));
  int err = 0;
  const char* message = gzerror(gz, &err);
  const bool failed = n < 0 || (err != Z_OK && err != Z_STREAM_END);
  const std::string reason = message ? message : "";
  gzclose(gz);
  if (failed) return absl::DataLossError(absl::StrCat("'", path, "' is a damaged gzip file: ", reason));
  return out;
}

}  // namespace mmst::sources
