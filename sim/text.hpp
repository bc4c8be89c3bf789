#pragma once
// Small text helpers shared by the loaders and writers: trimming, CSV fields, numbers as text.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace cohpack {

// `s` without leading and trailing blanks (space, tab, CR, LF).
std::string trim(std::string_view s);

// The comma-separated fields of one CSV line, each trimmed (no quoting: cohpack's CSVs have
// none). A trailing comma gives a last empty field. With max_fields > 0 the last field takes the
// rest of the line, commas included.
std::vector<std::string> split_csv(std::string_view line, std::size_t max_fields = 0);

// The shortest text that reads back as the same double (3, 7.5e-05, 0.1; nan, inf, -inf).
std::string shortest(double x);

// As an ostream prints it by default: 6 significant digits (0.000123457, 1e+20), for messages.
std::string general(double x);

}  // namespace cohpack
