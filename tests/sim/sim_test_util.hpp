// Helpers shared by the simulator tests.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "dvio/error.hpp"

namespace dvio::simtest {

inline std::string scenarioFile() { return std::string(DVIO_SOURCE_DIR) + "/configs/scenarios/icewater.yaml"; }

/// A fresh, empty folder under the build tree's test area.
inline std::string freshDir(const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path d = fs::path(DVIO_TEST_BUILD_DIR) / "test_tmp" / "sim" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

inline std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// Runs f, expects an InputError whose message contains every one of `parts`.
template <class F>
void expectInputError(F&& f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "message: " << msg << "\nmissing: " << p;
  }
}

}  // namespace dvio::simtest
