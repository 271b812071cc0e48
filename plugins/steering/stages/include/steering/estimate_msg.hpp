// The localization estimate steering.dich consumes is a standard message of the SDK (so that any localizer,
// not only DICH, can feed it): dichflow::msgs::LocalizationEstimate in <dichflow/msgs/route.hpp>.
#pragma once

#include <dichflow/msgs/route.hpp>
