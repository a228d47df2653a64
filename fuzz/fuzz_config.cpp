// libFuzzer target: the config loader with includes and --set overrides.  The input is split at
// "\n---8<---\n" into the case file, the file it may include (inc.yaml, also under the name
// common.yaml) and the --set assignments (one per line).
#include <sstream>
#include <vector>

#include "dvio/runtime/config.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using dvio::fuzz::part;
  const std::string all(reinterpret_cast<const char*>(data), size);
  const std::string sep = "\n---8<---\n";
  const std::string main_file = dvio::fuzz::writeFile("case.yaml", part(all, sep, 0));
  dvio::fuzz::writeFile("inc.yaml", part(all, sep, 1));
  dvio::fuzz::writeFile("common.yaml", part(all, sep, 1));
  std::vector<std::string> sets;
  std::istringstream lines(part(all, sep, 2));
  for (std::string l; std::getline(lines, l);) sets.push_back(l);
  dvio::fuzz::expectOnlyDvioErrors([&] {
    const dvio::RunConfig rc = dvio::loadRunConfig(main_file, sets);
    // What the estimator does next with each plugin section: validate it against a schema.
    dvio::ParamSchema schema;
    schema.add("sigma", 0.05, "m/s", "a number").range("sigma", 1e-6, 10.0);
    schema.add("n", 3, "", "an integer").range("n", 1.0, 100.0);
    schema.add("list", std::vector<double>{1.0, 2.0}, "m", "a list", 2);
    schema.add("mode", "a", "a choice", {"a", "b"});
    for (const auto& pc : rc.plugins)
      (void)dvio::validateParams(schema, &pc.section, "plugins." + pc.instance, pc.instance, rc.root);
    (void)dvio::toYaml(rc.root);
  });
  return 0;
}
