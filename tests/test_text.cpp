// The shared text helpers (sim/text.hpp) that the scene loader, the state reader, the report and
// the VTK writers use.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "sim/text.hpp"

using cohpack::general;
using cohpack::shortest;
using cohpack::split_csv;
using cohpack::trim;
using Fields = std::vector<std::string>;

TEST_CASE("text: trim removes blanks at both ends only", "[text]") {
  CHECK(trim("  a b \t\r\n") == "a b");
  CHECK(trim("\r\n") == "");
  CHECK(trim("") == "");
  CHECK(trim("x") == "x");
}

TEST_CASE("text: split_csv fields, trailing commas and the rest-of-line field", "[text]") {
  CHECK(split_csv("id, x ,y") == Fields{"id", "x", "y"});
  CHECK(split_csv("a,,b") == Fields{"a", "", "b"});
  CHECK(split_csv("a,b,") == Fields{"a", "b", ""});
  CHECK(split_csv("a,b\r") == Fields{"a", "b"});
  CHECK(split_csv("") == Fields{""});
  CHECK(split_csv("a,b,c,d", 2) == Fields{"a", "b,c,d"});
  CHECK(split_csv("a,b", 5) == Fields{"a", "b"});
}

TEST_CASE("text: shortest reads back as the same double; general as an ostream", "[text]") {
  for (const double x : {0.1, 1e-3, 7.5e-05, 3.0, -2.5e300, 2.0000000000000004e-3,
                         std::numeric_limits<double>::denorm_min()})
    CHECK(std::stod(shortest(x)) == x);
  CHECK(shortest(1e-3) == "0.001");
  CHECK(shortest(3.0) == "3");
  CHECK(shortest(std::nan("")) == "nan");
  CHECK(shortest(-std::numeric_limits<double>::infinity()) == "-inf");
  CHECK(general(1.0 / 3.0) == "0.333333");
  CHECK(general(1e20) == "1e+20");
}
