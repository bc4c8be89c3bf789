// The repository is self-contained: no file in it points at the reference folder beside it
// (the reference folder of its authors), which a clone does not have.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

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
