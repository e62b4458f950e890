#pragma once
// SHA-256 (OpenSSL) of bytes, as lowercase hex: the identity of a checkpoint file, the same digest
// `sha256sum` prints, on any platform and standard library.

#include <string>
#include <string_view>

namespace mmst {

std::string Sha256Hex(std::string_view bytes);

}  // namespace mmst
