#pragma once
// Strict attribute parsing for the XML sources: pugixml's as_double() turns "ten" into 0.

#include <cmath>
#include <cstdlib>

#include <string>

#include <pugixml.hpp>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"

namespace mmst::sources {

/// The attribute as a finite number; `fallback` when absent; NaN when present but not a number.
inline double StrictDouble(const pugi::xml_attribute& attribute, double fallback = NAN) {
  if (!attribute) return fallback;
  const char* text = attribute.value();
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  while (end && (*end == ' ' || *end == '\t')) ++end;
  if (end == text || *end != '\0' || !std::isfinite(value)) return NAN;
  return value;
}

/// Parses `xml` into `doc` and returns its root element `root`; errors name `file`, the byte offset,
/// and what the file was expected to be (`what`).
inline absl::StatusOr<pugi::xml_node> ParseXmlRoot(pugi::xml_document& doc, const std::string& xml,
                                                   const std::string& file, const char* root,
                                                   const char* what) {
  const auto parsed = doc.load_buffer(xml.data(), xml.size());
  if (!parsed) {
    return absl::InvalidArgumentError(
        absl::StrCat(file, ": XML error at byte ", parsed.offset, ": ", parsed.description()));
  }
  const auto node = doc.child(root);
  if (!node) {
    return absl::InvalidArgumentError(absl::StrCat(file, ": no <", root, "> root element; not ", what));
  }
  return node;
}

}  // namespace mmst::sources
