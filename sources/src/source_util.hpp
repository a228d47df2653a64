// Small helpers shared by the recording readers (sources/).
#pragma once

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace dvio::sources {

inline std::vector<std::string> splitCsv(const std::string& s) {
  std::vector<std::string> f;
  std::string cur;
  auto strip = [](std::string x) {
    const size_t a = x.find_first_not_of(" \t"), b = x.find_last_not_of(" \t\r");
    return a == std::string::npos ? std::string() : x.substr(a, b - a + 1);
  };
  for (char c : s) {
    if (c == ',') {
      f.push_back(strip(cur));
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  f.push_back(strip(cur));
  return f;
}

/// Integer first fields (ns) of the first and last data rows ('#' lines skipped), read from the
/// file's two ends only.
inline std::pair<std::optional<std::int64_t>, std::optional<std::int64_t>> csvFirstLastNs(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::pair<std::optional<std::int64_t>, std::optional<std::int64_t>> out;
  if (!in) return out;
  auto parse = [](const std::string& l) -> std::optional<std::int64_t> {
    if (l.empty() || l[0] == '#' || l[0] == '\r') return std::nullopt;
    char* end = nullptr;
    const long long x = std::strtoll(l.c_str(), &end, 10);
    if (end == l.c_str()) return std::nullopt;
    return x;
  };
  std::string line;
  while (std::getline(in, line))
    if ((out.first = parse(line))) break;
  in.clear();
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = size > 4096 ? size - 4096 : 0;
  in.seekg(from);
  std::string tail(static_cast<size_t>(size - from), '\0');
  in.read(tail.data(), static_cast<std::streamsize>(tail.size()));
  size_t e = tail.size();
  while (e > 0) {
    const size_t b = tail.rfind('\n', e - 1);
    const size_t s0 = b == std::string::npos ? 0 : b + 1;
    if ((out.second = parse(tail.substr(s0, e - s0)))) break;
    if (b == std::string::npos) break;
    e = b;
  }
  return out;
}

bool isEurocFolder(const std::string& path);

}  // namespace dvio::sources
