// The repository is self-contained: no file in it points at the reference folder beside it
// (the reference folder of its authors), which a clone does not have.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

TEST_CASE("repository: nothing refers to a file outside it", "[repository]") {
  const fs::path root(COHPACK_SOURCE_DIR);
  // Spelled in two pieces so that this file does not match itself.
  const std::string outside = std::string("shar") + "ed";
  const std::regex pattern(outside + "/(physics|paper|design|liggghts)|\\.\\./" + outside + "\\b|" +
                           "\"" + outside + "\" / \"(physics|paper)\"");
  std::vector<std::string> hits;
  std::size_t scanned = 0;
  for (auto it = fs::recursive_directory_iterator(root); it != fs::recursive_directory_iterator();
       ++it) {
    const std::string name = it->path().filename().string();
    if (it->is_directory() && (name == ".git" || name.rfind("build", 0) == 0 || name == "out")) {
      it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file()) continue;
    const std::string ext = it->path().extension().string();
    if (ext == ".png" || ext == ".gz" || ext == ".ogv" || ext == ".bin") continue;
    std::ifstream in(it->path(), std::ios::binary);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n)
      if (std::regex_search(line, pattern))
        hits.push_back(fs::relative(it->path(), root).string() + ":" + std::to_string(n) + ": " +
                       line.substr(0, 120));
    ++scanned;
  }
  CHECK(scanned > 100);
  std::ostringstream all;
  for (const std::string& h : hits) all << h << "\n";
  INFO(all.str());
  CHECK(hits.empty());
}

// The libFuzzer build (tests/fuzz/CMakeLists.txt, clang, only in CI's fuzz step) compiles the scene
// loader's sources itself: every sim/*.cpp behind a header that scene.cpp reaches, directly or
// through other sim headers, must be in its list, or that step fails to link (stop 25's CI).
TEST_CASE("repository: the fuzz build lists every source the scene loader needs", "[repository]") {
  const fs::path root(COHPACK_SOURCE_DIR);
  const auto slurp = [&](const fs::path& p) {
    std::ifstream in(root / p);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  };
  const std::string fuzz_cmake = slurp("tests/fuzz/CMakeLists.txt");
  REQUIRE(fuzz_cmake.find("${COHPACK_ROOT}/sim/scene.cpp") != std::string::npos);
  const std::regex include("#include \"(sim/[A-Za-z0-9_]+)\\.hpp\"");
  std::vector<std::string> todo = {"sim/scene.cpp"}, seen;
  std::vector<std::string> missing;
  while (!todo.empty()) {
    const std::string file = todo.back();
    todo.pop_back();
    if (std::find(seen.begin(), seen.end(), file) != seen.end()) continue;
    seen.push_back(file);
    const std::string text = slurp(file);
    for (auto m = std::sregex_iterator(text.begin(), text.end(), include);
         m != std::sregex_iterator(); ++m) {
      const std::string stem = (*m)[1].str();
      todo.push_back(stem + ".hpp");
      if (!fs::exists(root / (stem + ".cpp"))) continue;  // header-only
      todo.push_back(stem + ".cpp");
      if (fuzz_cmake.find("${COHPACK_ROOT}/" + stem + ".cpp") == std::string::npos)
        missing.push_back(stem + ".cpp (reached from " + file + ")");
    }
  }
  CHECK(seen.size() > 4);
  std::ostringstream all;
  for (const std::string& m : missing) all << m << "\n";
  INFO("add to scene_fuzzer in tests/fuzz/CMakeLists.txt:\n" << all.str());
  CHECK(missing.empty());
}
