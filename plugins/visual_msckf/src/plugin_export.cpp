// The loadable module: exports the visual MSCKF plugin's factory and ABI stamp (plugin.hpp).
#include "dvio/plugin.hpp"
#include "visual_msckf/visual_msckf.hpp"

DVIO_PLUGIN_EXPORT(dvio::visual::VisualMsckf)
