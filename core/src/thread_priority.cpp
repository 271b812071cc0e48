#include "thread_priority.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace dichflow {

namespace {
// setpriority(PRIO_PROCESS, tid) addresses one thread on Linux (POSIX would mean the whole process).
id_t this_tid() { return static_cast<id_t>(::syscall(SYS_gettid)); }
}  // namespace

std::string set_this_thread_nice(int nice) {
  if (::setpriority(PRIO_PROCESS, this_tid(), nice) == 0) return {};
  return std::strerror(errno);
}

int this_thread_nice() {
  errno = 0;
  return ::getpriority(PRIO_PROCESS, this_tid());
}

}  // namespace dichflow
