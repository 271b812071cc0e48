// Scripted key input for tests and repeatable drives.
//
// Format: one step per line, `TOKEN [HOLD_SECONDS]`; blank lines and lines starting with '#' are ignored.
// TOKEN is a key name accepted by parse_key_name() (forward, spin_left, up, space, w, ...), or
// `raw:BYTES` where BYTES are fed through the terminal KeyDecoder (escapes: \e ESC, \xHH, \s space,
// \t, \n, \\). HOLD_SECONDS (default 0) is the time to wait after the step before the next one.
#pragma once

#include <chrono>
#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

#include "dichflow/teleop/keys.hpp"
#include "dichflow/teleop/terminal.hpp"

namespace dichflow::teleop {

struct ScriptStep {
  std::vector<Key> keys;  ///< keys pressed at the start of the step (raw: tokens may give several)
  double hold_s = 0.0;
  int line = 0;           ///< source line, for messages
};
using Script = std::vector<ScriptStep>;

/// Throws TeleopError naming the line for bad tokens / hold values.
Script parse_script(std::istream& in);
Script parse_script_text(const std::string& text);
Script parse_script_file(const std::string& path);

/// When each key of the script is pressed, relative to the start [s].
struct TimedKey {
  double t_s;
  Key key;
};
std::vector<TimedKey> script_timeline(const Script& s);
double script_duration(const Script& s);

/// Plays a script in real time (time_scale < 1 plays faster). The clock starts at the first poll().
class ScriptedKeySource : public KeySource {
 public:
  explicit ScriptedKeySource(Script script, double time_scale = 1.0);
  std::vector<Key> poll(std::chrono::milliseconds timeout) override;
  bool finished() const override;

 private:
  std::vector<TimedKey> timeline_;
  double end_s_;
  double time_scale_;
  std::size_t next_ = 0;
  bool started_ = false;
  std::chrono::steady_clock::time_point start_;
  bool done_ = false;
};

}  // namespace dichflow::teleop
