#pragma once
// Numbers and user text as messages print them: short, whatever the input. A message quotes
// what the user wrote, and a value of 300 digits or 900 KB would bury the problem it names.

#include <cstdio>
#include <string>
#include <string_view>

namespace chute {

// Four significant digits, however large or small.
inline std::string brief(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// A byte count with a decimal unit: "61 TB", "2.5 GB", "512 B".
inline std::string brief_bytes(double bytes) {
  constexpr const char* kUnits[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB", "ZB", "YB"};
  std::size_t unit = 0;
  while (bytes >= 1000 && unit + 1 < std::size(kUnits)) bytes /= 1000, ++unit;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.3g %s", bytes, kUnits[unit]);
  return buf;
}

inline constexpr std::size_t kMaxEchoedCharacters = 80;

// User text as a message quotes it: control characters as \xNN (a NUL would end the message
// where main prints it), and beyond `limit` characters cut (at a character boundary, so the
// message stays UTF-8) with "..." and the full length.
inline std::string excerpt(std::string_view text, std::size_t limit = kMaxEchoedCharacters) {
  constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  std::size_t characters = 0, total = 0;
  for (const char c : text) total += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto byte = static_cast<unsigned char>(text[i]);
    const bool starts_character = (byte & 0xC0) != 0x80;
    if (starts_character && characters == limit && total > limit) {
      return out + "... (" + std::to_string(total) + " characters)";
    }
    if (starts_character) ++characters;
    if (byte < 0x20 || byte == 0x7f) {
      out += "\\x";
      out += kHex[byte >> 4];
      out += kHex[byte & 0xF];
    } else {
      out += text[i];
    }
  }
  return out;
}

}  // namespace chute
