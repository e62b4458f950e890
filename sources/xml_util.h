#pragma once
// Strict attribute parsing for the XML sources: pugixml's as_double() turns "ten" into 0.

#include <cmath>
#include <cstdlib>

#include <pugixml.hpp>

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

}  // namespace mmst::sources
