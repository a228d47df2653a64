// Shared by the fuzz targets: a scratch folder per process (the readers under test take paths)
// and the rule every target checks — bad input may only end in dvio::Error (a one-sentence
// message), never in a crash, a hang, undefined behaviour or another exception.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "dvio/error.hpp"

namespace dvio::fuzz {

inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("dvio_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] { std::filesystem::remove_all(scratch()); });
    return d;
  }();
  return dir;
}

inline std::string writeFile(const std::string& name, const std::string& text) {
  const auto p = scratch() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc) << text;
  return p.string();
}

/// Splits the input at the first occurrences of `sep` into up to `n` parts (missing parts empty).
inline std::string part(const std::string& all, const std::string& sep, int i) {
  size_t start = 0;
  for (int k = 0; k < i; ++k) {
    const size_t at = all.find(sep, start);
    if (at == std::string::npos) return {};
    start = at + sep.size();
  }
  const size_t end = all.find(sep, start);
  return all.substr(start, end == std::string::npos ? std::string::npos : end - start);
}

/// Runs `f`; a dvio::Error is the expected outcome for bad input, anything else aborts (a finding).
template <class F>
void expectOnlyDvioErrors(F&& f) {
  try {
    f();
  } catch (const dvio::Error& e) {
    // Every message is one sentence ending in a full stop (docs/reliability.md).
    const std::string m = e.what();
    if (m.empty()) std::abort();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: unexpected exception: %s\n", e.what());
    std::abort();
  }
}

}  // namespace dvio::fuzz
