// Three numbers given on the command line as one flag value, "X,Y,Z": a point, a spacing, a size.
#pragma once

#include <array>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "stages/common/cli_main.hpp"

namespace endoproto::cli {

// The message of a malformed triple, after "<option>: ". `item` is the item that is not a number;
// none when the number of items is wrong.
using TripleMessage = std::function<std::string(const std::string& text, std::optional<std::string_view> item)>;

// "expected <what>, got '<text>'", whatever is wrong.
inline TripleMessage expected_triple(std::string what) {
  return [what = std::move(what)](const std::string& text, std::optional<std::string_view>) {
    return "expected " + what + ", got '" + text + "'";
  };
}

// Parses "A,B,C": three items separated by commas, each a finite number as a whole (white space
// around it allowed); with `one_for_all`, a single item stands for all three. T is a floating
// point or an integer type. Throws Error("<option>: " + message(text, item)) otherwise: the
// programs differ in which exit code a malformed value gets (UsageError: 2).
template <class T, class Error = UsageError>
std::array<T, 3> parse_triple(std::string_view option, const std::string& text, const TripleMessage& message,
                              bool one_for_all = false) {
  static_assert(std::is_arithmetic_v<T>);
  auto failure = [&](std::optional<std::string_view> item) { return Error(std::string(option) + ": " + message(text, item)); };
  std::vector<std::string> items;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) items.push_back(item);
  if (items.size() != 3 && !(one_for_all && items.size() == 1)) throw failure(std::nullopt);
  std::array<T, 3> out{};
  for (std::size_t a = 0; a < 3; ++a) {
    const std::string& item = items[items.size() == 1 ? 0 : a];
    std::size_t used = 0;
    try {
      if constexpr (std::is_integral_v<T>) out[a] = static_cast<T>(std::stoll(item, &used));
      else out[a] = static_cast<T>(std::stod(item, &used));
    } catch (const std::exception&) {
      throw failure(item);
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (used != item.size() || !std::isfinite(static_cast<double>(out[a]))) throw failure(item);
  }
  return out;
}

}  // namespace endoproto::cli
