// The client's end of the dead-man supervisor (supervisor_main.cpp): spawns it, tells it what the robot was
// commanded, and says goodbye on a clean close.
//
// Protocol on the supervisor's stdin, one byte each:
//   'M'  a moving command was just sent to the coordinator: stop the robot if the next one is later than the
//        command timeout
//   'S'  the robot was just stopped: no deadline
//   'Q'  a clean close (the robot was stopped): exit without touching the robot
// End of file without 'Q' (this process died, whatever the signal) makes the supervisor stop the robot at once.
// The supervisor writes one line on its stdout when its own connection is up ("ready") or failed ("error: ...").
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace dichflow::tfrog::detail {

class SupervisorLink {
 public:
  SupervisorLink() = default;
  ~SupervisorLink();
  SupervisorLink(const SupervisorLink&) = delete;
  SupervisorLink& operator=(const SupervisorLink&) = delete;

  /// Spawns `binary` for library `library_file` on `msq_key` and waits (at most `wait`) until its connection
  /// is up. Throws ConnectError naming the binary and what it said.
  void start(const std::string& binary, const std::string& library_file, int msq_key,
             std::chrono::milliseconds command_timeout, std::chrono::milliseconds wait);
  bool running() const { return pid_.load() > 0; }
  pid_t pid() const { return pid_.load(); }
  /// Never blocks (a full pipe drops the byte: the supervisor is then hung itself).
  void notify(char what);
  /// 'Q', close, reap (waits at most ~200 ms).
  void close_clean();
  /// True once the supervisor is gone (its end of the socket closed: killed, crashed). Never blocks.
  bool gone();

  /// The binary to use: `configured`, else $DICHFLOW_TFROG_SUPERVISOR, else beside this module. "" when
  /// $DICHFLOW_TFROG_SUPERVISOR is "off" or "0".
  static std::string find_binary(const std::string& configured);

 private:
  std::mutex m_;  // the worker notifies while the destructor may close
  int fd_ = -1;
  std::atomic<pid_t> pid_{-1};  // status() may read it from any thread
};

}  // namespace dichflow::tfrog::detail
