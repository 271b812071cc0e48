// Internal: the scheduling priority of the calling thread (the control path's threads, see executor.cpp).
#pragma once

#include <string>

namespace dichflow {

// Sets the calling thread's nice value (Linux: per thread). Returns "" on success, else why it could not
// (e.g. "Permission denied": lowering nice below 0 needs CAP_SYS_NICE or a high enough RLIMIT_NICE).
std::string set_this_thread_nice(int nice);
// The calling thread's nice value.
int this_thread_nice();

}  // namespace dichflow
