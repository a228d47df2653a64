// The `synthetic:` dataset scheme (docs/dataset.md): registered by the simulator library itself,
// so that the dvio binary, the tests and the benchmarks open synthetic:SCENARIO?seed=N alike.
#pragma once

#include <string>
#include <vector>

namespace dvio::sim {

/// Folders searched for scenario NAME.yaml, in order: $DVIO_SCENARIO_PATH (colon-separated), the
/// installed share folder next to the running executable (../share/dvio/configs/scenarios), the
/// source tree's configs/scenarios.
std::vector<std::string> scenarioSearchPath();

/// Registers the scheme `synthetic` with openSource/openDataset: synthetic:WHAT?key=value&... is
/// sim::syntheticDataset(WHAT, query, scenario_dirs).  An explicit call rather than a static
/// registrar: the linker drops an unreferenced object of a static library, registrar and all.
void registerSyntheticScheme(std::vector<std::string> scenario_dirs = scenarioSearchPath());

}  // namespace dvio::sim
