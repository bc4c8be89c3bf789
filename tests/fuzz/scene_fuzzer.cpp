// libFuzzer target over scene text (issue 7): no input, however bad, may crash the scene loader,
// hang, allocate without bound or throw anything but cohpack::SceneError.
//
// Each input is parsed twice:
//   1. the whole input as a scene file, with no overrides;
//   2. if it holds a newline: the first line as one --set override ("section.key=value") and the
//      rest as the scene file.
// When a parse succeeds, its resolved scene (Scene::resolved_toml, written as OUT/scene.toml and
// meant to be re-runnable) must parse again and resolve to the same text.
//
// Build and run: scripts/fuzz.sh [SECONDS]  (see tests/fuzz/CMakeLists.txt).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include "sim/scene.hpp"

namespace {

// The resolved text without its comment lines (they name the source file and the --set list).
std::string strip_comments(const std::string& text) {
  std::string out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    const std::string_view line(text.data() + pos, nl - pos);
    if (line.empty() || line.front() != '#') {
      out += line;
      out += '\n';
    }
    pos = nl + 1;
  }
  return out;
}

[[noreturn]] void bug(const char* what, const std::string& detail) {
  std::fprintf(stderr, "\n*** scene_fuzzer: %s\n%s\n", what, detail.c_str());
  std::fflush(stderr);
  std::abort();
}

void one(const std::string& text, const std::vector<std::string>& overrides) {
  cohpack::Scene sc;
  try {
    sc = cohpack::parse_scene(text, "fuzz.toml", overrides);
  } catch (const cohpack::SceneError& e) {
    // The expected outcome for almost every input; the message must still be well formed.
    const std::string_view m = e.what();
    if (m.empty()) bug("SceneError with an empty message", "");
    return;
  } catch (const std::exception& e) {
    bug("parse_scene threw something other than SceneError", e.what());
  } catch (...) {
    bug("parse_scene threw a non-std exception", "");
  }

#ifndef COHPACK_FUZZ_NO_ROUNDTRIP
  // A scene that loaded: its resolved form must load again, to the same resolved form.
  try {
    const cohpack::Scene again = cohpack::parse_scene(sc.resolved_toml, "fuzz.toml", {});
    if (strip_comments(again.resolved_toml) != strip_comments(sc.resolved_toml))
      bug("resolved scene does not round-trip",
          "--- first:\n" + sc.resolved_toml + "--- second:\n" + again.resolved_toml);
  } catch (const cohpack::SceneError& e) {
    bug("resolved scene does not load again", std::string(e.what()) + "\n--- resolved:\n" +
                                                  sc.resolved_toml);
  }
#endif
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  one(text, {});
  const std::size_t nl = text.find('\n');
  if (nl != std::string::npos) one(text.substr(nl + 1), {text.substr(0, nl)});
  return 0;
}
