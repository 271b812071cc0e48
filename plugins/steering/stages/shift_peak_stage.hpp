// Registration of steering.shift_peak (built only when the dich plugin's message header is available).
#pragma once

#include <dichflow/plugin.hpp>

namespace dichflow::steering::stages {
void register_shift_peak(dichflow::PluginRegistrar& r);
}
