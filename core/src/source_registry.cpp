// The one source registry (source.hpp SourceKind) and the one scheme rule (uriScheme): every
// recording format and every in-process generator is found and opened here (docs/dataset.md
// "Sources").
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "dvio/error.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/runtime/registry.hpp"
#include "dvio/runtime/source.hpp"

namespace dvio {

namespace fs = std::filesystem;

namespace {

std::string percentDecode(const std::string& s, const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%') {
      if (i + 2 >= s.size() || !std::isxdigit(static_cast<unsigned char>(s[i + 1])) ||
          !std::isxdigit(static_cast<unsigned char>(s[i + 2])))
        throw InputError(fmt::format("dataset '{}': bad percent escape in '{}'.", uri, s));
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

/// `k=v&k2=v2` into `out`, percent-decoded; errors name `uri`.
void parseQuery(const std::string& query, const std::string& uri, std::map<std::string, std::string>& out) {
  size_t s = 0;
  while (s <= query.size()) {
    const size_t amp = query.find('&', s);
    const std::string kv = query.substr(s, amp == std::string::npos ? std::string::npos : amp - s);
    if (!kv.empty()) {
      const size_t eq = kv.find('=');
      if (eq == std::string::npos || eq == 0)
        throw InputError(fmt::format("dataset '{}': query item '{}' should be key=value.", uri, kv));
      const std::string k = percentDecode(kv.substr(0, eq), uri), v = percentDecode(kv.substr(eq + 1), uri);
      if (!out.emplace(k, v).second) throw InputError(fmt::format("dataset '{}': query key '{}' is given twice.", uri, k));
    }
    if (amp == std::string::npos) break;
    s = amp + 1;
  }
}

std::string knownSchemes(const std::vector<SourceKind>& ks) {
  std::vector<std::string> names;
  for (const auto& k : ks)
    if (!k.scheme.empty()) names.push_back(k.scheme);
  return names.empty() ? std::string("none") : fmt::format("{}", fmt::join(names, ", "));
}

std::string knownKinds(const std::vector<SourceKind>& ks) {
  std::vector<std::string> names;
  for (const auto& k : ks)
    if (k.probe) names.push_back(k.name);
  return names.empty() ? std::string("none registered") : fmt::format("{}", fmt::join(names, ", "));
}

}  // namespace

void registerSourceKind(const SourceKind& kind) {
  registryOf<SourceKind>().put(kind, [&](const SourceKind& k) { return k.name == kind.name; });
}

std::string uriScheme(const std::string& s) {
  const size_t colon = s.find(':');
  if (colon == std::string::npos || colon < 2 || !std::islower(static_cast<unsigned char>(s[0]))) return {};
  const bool name = std::all_of(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(colon), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return std::islower(u) || std::isdigit(u) || c == '_' || c == '-' || c == '+';
  });
  return name ? s.substr(0, colon) : std::string();
}

SourcePtr openSource(const std::string& uri_or_path, const SourceOptions& options) {
  const std::vector<SourceKind> ks = registryOf<SourceKind>().entries();
  // An explicit scheme (euroc:PATH, synthetic:...) names the kind whatever the rest looks like.
  const std::string scheme = uriScheme(uri_or_path);
  if (!scheme.empty())
    for (const auto& k : ks)
      if (k.scheme == scheme) return k.open(uri_or_path.substr(scheme.size() + 1), options);
  std::error_code ec;
  if (fs::exists(uri_or_path, ec)) {
    for (const auto& k : ks)
      if (k.probe && k.probe(uri_or_path)) return k.open(uri_or_path, options);
    throw InputError(fmt::format("{}: not a recording dvio reads (known kinds: {}).", uri_or_path, knownKinds(ks)));
  }
  if (!scheme.empty())
    throw InputError(fmt::format("dataset '{}': neither a file or folder nor a known source scheme (known: {}).",
                                 uri_or_path, knownSchemes(ks)));
  throw InputError(fmt::format("{}: no such file or directory.", uri_or_path));
}

DatasetUri parseDatasetUri(const std::string& uri) {
  DatasetUri u;
  u.scheme = uriScheme(uri);
  if (u.scheme.empty()) throw InputError(fmt::format("dataset '{}': expected scheme:what?key=value.", uri));
  const std::string rest = uri.substr(u.scheme.size() + 1);
  const size_t q = rest.find('?');
  u.what = percentDecode(rest.substr(0, q), uri);
  if (q != std::string::npos) parseQuery(rest.substr(q + 1), uri, u.query);
  return u;
}

void registerDatasetScheme(const std::string& scheme, DatasetGenerator generator) {
  SourceKind k;
  k.name = "in-process '" + scheme + ":' source";
  k.scheme = scheme;
  k.open = [scheme, generator = std::move(generator)](const std::string& rest, const SourceOptions&) {
    const std::string uri = scheme + ":" + rest;
    const DatasetUri u = parseDatasetUri(uri);
    Dataset ds = generator(u.what, u.query);
    ds.source = uri;
    return memorySource(std::make_shared<const Dataset>(std::move(ds)));
  };
  registerSourceKind(k);
}

Dataset openDataset(const std::string& uri_or_dir, const std::vector<MeasurementReader>& extra_readers) {
  return readAll(*openSource(uri_or_dir), extra_readers);
}

}  // namespace dvio
