// Keyboard teleoperation: keys, escape-sequence decoding, key -> action -> (v, omega) mapping.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace dichflow::teleop {

class TeleopError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class KeyKind { Char, Up, Down, Left, Right, Escape, Unknown };

/// One decoded key press. ch is the byte for KeyKind::Char (control characters included, e.g. '\x03').
struct Key {
  KeyKind kind = KeyKind::Unknown;
  char ch = 0;
  static Key character(char c) { return Key{KeyKind::Char, c}; }
  static Key special(KeyKind k) { return Key{k, 0}; }
  friend bool operator==(const Key&, const Key&) = default;
};
std::string to_string(const Key& k);

/// Turns a byte stream from a terminal into keys. Arrow keys arrive as ESC [ A..D (or ESC O A..D in
/// application-cursor mode). A lone ESC is only known to be a key when no further byte follows within
/// escape_timeout_s, so the caller must call flush() when its poll times out.
class KeyDecoder {
 public:
  explicit KeyDecoder(double escape_timeout_s = 0.05) : escape_timeout_s_(escape_timeout_s) {}
  /// Feed one byte received at time now_s; returns the keys completed by it (0, 1 or 2 keys).
  std::vector<Key> feed(unsigned char byte, double now_s);
  /// Emit a pending lone ESC if it has waited longer than the escape timeout (or force=true).
  std::vector<Key> flush(double now_s, bool force = false);
  bool pending() const { return state_ != State::Ground; }

 private:
  enum class State { Ground, Escape, Csi, Ss3 };
  State state_ = State::Ground;
  double escape_time_ = 0.0;
  double escape_timeout_s_;
};

enum class Action { Forward, ForwardLeft, ForwardRight, SpinLeft, SpinRight, Stop, Quit };
std::string to_string(Action a);

/// The fixed key table (see plugins/teleop/README.md). Unmapped keys give nullopt.
std::optional<Action> action_for(const Key& k);

struct KeyBinding {
  Action action;
  std::string keys;  ///< human-readable list, e.g. "w, Up"
};
const std::vector<KeyBinding>& key_table();

struct Velocity {
  double v = 0.0;      ///< [m/s]
  double omega = 0.0;  ///< [rad/s], positive = turn left
  friend bool operator==(const Velocity&, const Velocity&) = default;
};

struct TeleopParams {
  double v = 0.3;           ///< [m/s] forward speed (thesis Table 5.1)
  double turn_omega = 0.3;  ///< [rad/s] forward-left / forward-right
  double spin_omega = 0.5;  ///< [rad/s] spin in place
  /// 0: latched — a key sets the command until another key changes it. > 0: dead-man — the command
  /// reverts to stop when no movement key arrived for this long (hold the key: terminal auto-repeat
  /// typically starts after ~0.5 s, so use >= 0.6 s).
  double hold_timeout_s = 0.0;
};

/// The (v, omega) an action requests. Quit and Stop both give (0, 0).
Velocity velocity_for(Action a, const TeleopParams& p);

/// Latched / dead-man command state. Not thread-safe.
class TeleopState {
 public:
  explicit TeleopState(TeleopParams p = {});
  /// Apply a key at time now_s; returns the action if the key is mapped.
  std::optional<Action> press(const Key& k, double now_s);
  void apply(Action a, double now_s);
  /// The command to send at time now_s.
  Velocity current(double now_s) const;
  bool quit_requested() const { return quit_; }
  const TeleopParams& params() const { return params_; }

 private:
  TeleopParams params_;
  Velocity cmd_;
  double last_press_ = 0.0;
  bool quit_ = false;
};

/// Help text listing the keys and the velocities they command (shown at start).
std::string help_text(const TeleopParams& p);

/// Parse a key name as used by scripts: action names (forward, forward_left, forward_right, spin_left,
/// spin_right, stop, quit), key names (up, down, left, right, space, esc, ctrl-c), or one character.
/// Throws TeleopError for an unknown name.
Key parse_key_name(std::string_view name);

}  // namespace dichflow::teleop
