#include "traction/calib/number.hpp"

#include <charconv>
#include <cmath>
#include <system_error>

namespace traction::calib {

std::optional<double> parse_number(std::string_view text) {
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
    if (!text.empty() && text.front() == '-') return std::nullopt;  // "+-1"
  }
  double v = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (end != text.data() + text.size() || text.empty()) return std::nullopt;
  if (ec == std::errc::result_out_of_range) {
    // Overflow (underflow to a subnormal is not an error for from_chars): +-inf, as strtod.
    return text.front() == '-' ? -HUGE_VAL : HUGE_VAL;
  }
  if (ec != std::errc()) return std::nullopt;
  return v;
}

std::optional<double> parse_finite_number(std::string_view text) {
  const std::optional<double> v = parse_number(text);
  if (!v || !std::isfinite(*v)) return std::nullopt;
  return v;
}

}  // namespace traction::calib
