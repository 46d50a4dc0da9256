// A number as the stage's messages and reports print it: `digits` significant digits, the
// stream's default notation.
#pragma once

#include <sstream>
#include <string>

namespace endoproto {

inline std::string number_text(double v, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace endoproto
