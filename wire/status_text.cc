#include "wire/status_text.h"

#include <cstdio>

#include "absl/status/status.h"

namespace mmst::wire {
namespace {

// Appends `c` as it may appear in a details text; `quoted` also escapes the quote itself.
void Escape(unsigned char c, bool quoted, std::string& out) {
  if (c >= 0x20 && c < 0x7f && !(quoted && (c == '\'' || c == '\\'))) {
    out.push_back(static_cast<char>(c));
    return;
  }
  char hex[5];
  std::snprintf(hex, sizeof(hex), "\\x%02x", c);
  out += hex;
}

}  // namespace

std::string QuoteClient(std::string_view s, size_t max_bytes) {
  std::string out = "'";
  const size_t keep = s.size() > max_bytes ? max_bytes : s.size();
  for (size_t i = 0; i < keep; ++i) Escape(static_cast<unsigned char>(s[i]), true, out);
  out += s.size() > keep ? "...' (" + std::to_string(s.size()) + " bytes)" : "'";
  return out;
}

std::string BoundDetails(std::string_view details, size_t max_bytes) {
  std::string out;
  for (size_t i = 0; i < details.size(); ++i) {
    std::string piece;
    Escape(static_cast<unsigned char>(details[i]), false, piece);
    if (out.size() + piece.size() > max_bytes) {
      return out + "... (" + std::to_string(details.size()) + " bytes)";
    }
    out += piece;
  }
  return out;
}

std::string CodeName(int code) {
  const std::string name = absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
  return name.empty() ? "UNKNOWN" : name;
}

}  // namespace mmst::wire
