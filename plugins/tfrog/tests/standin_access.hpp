// Test access to the stand-in libypspur.so (the same file the stages dlopen, so the same handle and state)
// and to its call log.
#pragma once

#include <dlfcn.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace tfrog_test {

inline const std::string kStandinDir = DICHFLOW_YPSPUR_STANDIN_DIR;

struct Standin {
  void* handle = nullptr;
  void (*reset)() = nullptr;
  int (*set_mode)(const char*) = nullptr;
  void (*release_stalls)() = nullptr;
  int (*stalled_calls)() = nullptr;
  void (*last_vel)(double*, double*) = nullptr;
  void (*state)(double*, double*, double*, double*, double*) = nullptr;
  void (*limits)(double*, double*, double*, double*) = nullptr;
  long (*call_count)() = nullptr;

  Standin() {
    const std::string file = kStandinDir + "/libypspur.so";
    handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) throw std::runtime_error("cannot load the stand-in " + file + ": " + dlerror());
    sym(reset, "dichflow_standin_reset");
    sym(set_mode, "dichflow_standin_set_mode");
    sym(release_stalls, "dichflow_standin_release_stalls");
    sym(stalled_calls, "dichflow_standin_stalled_calls");
    sym(last_vel, "dichflow_standin_last_vel");
    sym(state, "dichflow_standin_state");
    sym(limits, "dichflow_standin_limits");
    sym(call_count, "dichflow_standin_call_count");
  }
  template <class F>
  void sym(F& f, const char* name) {
    f = reinterpret_cast<F>(dlsym(handle, name));
    if (!f) throw std::runtime_error(std::string("stand-in lacks ") + name);
  }
  std::pair<double, double> vel() const {
    double v = 0, w = 0;
    last_vel(&v, &w);
    return {v, w};
  }
};

inline Standin& standin() {
  static Standin s;
  return s;
}

struct LogLine {
  double t = 0;  // CLOCK_MONOTONIC seconds (= steady_clock on Linux)
  std::string fn;
  std::vector<std::string> args;
  bool is_vel() const { return fn == "YPSpur_vel" && args.size() == 2; }
  bool is_zero_vel() const { return is_vel() && std::stod(args[0]) == 0.0 && std::stod(args[1]) == 0.0; }
  double v() const { return std::stod(args.at(0)); }
  double w() const { return std::stod(args.at(1)); }
};

inline std::vector<LogLine> read_log(const std::string& path) {
  std::vector<LogLine> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    LogLine l;
    ls >> l.t >> l.fn;
    std::string a;
    while (ls >> a) l.args.push_back(a);
    if (!l.fn.empty()) out.push_back(l);
  }
  return out;
}

inline int find_fn(const std::vector<LogLine>& log, const std::string& fn, int from = 0) {
  for (int i = from; i < static_cast<int>(log.size()); ++i)
    if (log[i].fn == fn) return i;
  return -1;
}
inline int last_moving_vel(const std::vector<LogLine>& log) {
  for (int i = static_cast<int>(log.size()) - 1; i >= 0; --i)
    if (log[i].is_vel() && !log[i].is_zero_vel()) return i;
  return -1;
}
inline int last_vel(const std::vector<LogLine>& log) {
  for (int i = static_cast<int>(log.size()) - 1; i >= 0; --i)
    if (log[i].is_vel()) return i;
  return -1;
}

inline double mono_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

template <class Pred>
bool wait_for(Pred p, std::chrono::milliseconds budget) {
  const auto end = std::chrono::steady_clock::now() + budget;
  while (std::chrono::steady_clock::now() < end) {
    if (p()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return p();
}

}  // namespace tfrog_test
