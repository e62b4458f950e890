#pragma once
// Error details that always reach the caller. A status travels in the response's trailing
// metadata, which the client bounds (8 KB by default): a details text that quotes a long client
// string would be replaced by RESOURCE_EXHAUSTED on the caller's side, and a control character
// can break logs. So every quoted client string is escaped and shortened, and every details text
// is bounded as a whole.

#include <cstddef>
#include <string>
#include <string_view>

namespace mmst::wire {

/// Most bytes of one client string quoted in a details text, and of a whole details text.
inline constexpr size_t kMaxQuotedBytes = 64;
inline constexpr size_t kMaxDetailsBytes = 1024;

/// `s` in single quotes, bytes outside printable ASCII written \xNN (a quote or backslash escaped
/// too); longer than `max_bytes` it is cut, and the text says how long it was:
/// 'abc...' (9000 bytes).
std::string QuoteClient(std::string_view s, size_t max_bytes = kMaxQuotedBytes);

/// The canonical name of a status code ("RESOURCE_EXHAUSTED"; "UNKNOWN" outside the 17 defined):
/// gRPC's codes and absl's are the same numbers with the same names. For reports and metric labels.
std::string CodeName(int code);

/// Details as sent: non-printable bytes escaped \xNN, cut to `max_bytes` with "... (N bytes)".
std::string BoundDetails(std::string_view details, size_t max_bytes = kMaxDetailsBytes);

}  // namespace mmst::wire
