// scripts/setup.sh as a user who is not root: with sudo it installs through sudo; without it, it
// lists what is missing and how to install it, and exits 1 (not 127, "sudo: command not found").
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

namespace fs = std::filesystem;

namespace {

struct Shell {
  int code;
  std::string output;
};

Shell sh(const std::string& cmd) {
  FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
  REQUIRE(pipe);
  std::string out;
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), int(buf.size()), pipe)) out += buf.data();
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

void shim(const fs::path& dir, const std::string& name, const std::string& body) {
  const fs::path f = dir / name;
  std::ofstream(f) << "#!/bin/sh\n" << body << "\n";
  fs::permissions(f, fs::perms::owner_all);
}

}  // namespace

TEST_CASE("setup.sh: not root, with and without sudo", "[setup]") {
  const fs::path bin = fs::temp_directory_path() / ("cohpack_setup_" + std::to_string(getpid()));
  fs::remove_all(bin);
  fs::create_directories(bin);
  // A user (uid 1000) on whose machine no package is installed.
  shim(bin, "id", "echo 1000");
  shim(bin, "dpkg-query", "exit 1");
  const std::string script = std::string(COHPACK_SOURCE_DIR) + "/scripts/setup.sh";
  const std::string run = "env PATH=" + bin.string() + " /bin/bash " + script;

  SECTION("no sudo: the packages and the command, exit 1") {
    const Shell r = sh(run);
    INFO(r.output);
    CHECK(r.code == 1);
    CHECK(r.output.find("no sudo") != std::string::npos);
    CHECK(r.output.find("apt-get install --no-install-recommends") != std::string::npos);
    for (const char* p : {"libvtk9-dev", "libosmesa6-dev", "catch2", "libexpat1-dev", "voro++-dev"})
      CHECK(r.output.find(p) != std::string::npos);
    CHECK(r.output.find("clang") == std::string::npos);  // only with --fuzz
  }
  SECTION("sudo: apt-get through it, the fuzz tools only with --fuzz") {
    shim(bin, "sudo", "echo \"$@\" >> " + (bin / "sudo.log").string());
    Shell r = sh(run);
    INFO(r.output);
    CHECK(r.code == 0);
    std::ifstream in(bin / "sudo.log");
    std::stringstream log;
    log << in.rdbuf();
    CHECK(log.str().find("apt-get update") != std::string::npos);
    CHECK(log.str().find("apt-get install -y -qq --no-install-recommends") != std::string::npos);
    CHECK(log.str().find("libvtk9-dev") != std::string::npos);
    CHECK(log.str().find("clang") == std::string::npos);
    r = sh(run + " --fuzz");
    CHECK(r.code == 0);
    std::ifstream in2(bin / "sudo.log");
    std::stringstream log2;
    log2 << in2.rdbuf();
    CHECK(log2.str().find("libclang-rt-14-dev") != std::string::npos);
  }
  SECTION("an unknown option is refused") {
    const Shell r = sh(run + " --everything");
    CHECK(r.code == 2);
    CHECK(r.output.find("--everything") != std::string::npos);
  }
  fs::remove_all(bin);
}
