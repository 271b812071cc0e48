#include "dichflow/teleop/keys.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace dichflow::teleop {

std::string to_string(const Key& k) {
  switch (k.kind) {
    case KeyKind::Up: return "Up";
    case KeyKind::Down: return "Down";
    case KeyKind::Left: return "Left";
    case KeyKind::Right: return "Right";
    case KeyKind::Escape: return "Esc";
    case KeyKind::Unknown: return "Unknown";
    case KeyKind::Char: break;
  }
  const auto c = static_cast<unsigned char>(k.ch);
  if (c == ' ') return "Space";
  if (c < 0x20) return std::string("Ctrl-") + static_cast<char>('A' + c - 1);
  if (c >= 0x7f) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%02x", c);
    return buf;
  }
  return std::string(1, k.ch);
}

std::vector<Key> KeyDecoder::feed(unsigned char byte, double now_s) {
  std::vector<Key> out;
  switch (state_) {
    case State::Ground:
      if (byte == 0x1b) {
        state_ = State::Escape;
        escape_time_ = now_s;
      } else {
        out.push_back(Key::character(static_cast<char>(byte)));
      }
      break;
    case State::Escape:
      if (byte == '[') {
        state_ = State::Csi;
      } else if (byte == 'O') {
        state_ = State::Ss3;
      } else if (byte == 0x1b) {
        // ESC ESC: the first was a lone Escape, the second may start a sequence.
        out.push_back(Key::special(KeyKind::Escape));
        escape_time_ = now_s;
      } else {
        // Alt+key (ESC prefix). Reporting it as Unknown keeps Alt+w from both quitting and driving.
        state_ = State::Ground;
        out.push_back(Key::special(KeyKind::Unknown));
      }
      break;
    case State::Csi:
    case State::Ss3: {
      // CSI: parameter/intermediate bytes 0x20-0x3f, then one final byte 0x40-0x7e.
      if (state_ == State::Csi && byte >= 0x20 && byte <= 0x3f) break;
      KeyKind kind = KeyKind::Unknown;
      switch (byte) {
        case 'A': kind = KeyKind::Up; break;
        case 'B': kind = KeyKind::Down; break;
        case 'C': kind = KeyKind::Right; break;
        case 'D': kind = KeyKind::Left; break;
        default: break;
      }
      state_ = State::Ground;
      out.push_back(Key::special(kind));
      break;
    }
  }
  return out;
}

std::vector<Key> KeyDecoder::flush(double now_s, bool force) {
  std::vector<Key> out;
  if (state_ == State::Escape && (force || now_s - escape_time_ >= escape_timeout_s_)) {
    state_ = State::Ground;
    out.push_back(Key::special(KeyKind::Escape));
  } else if ((state_ == State::Csi || state_ == State::Ss3) &&
             (force || now_s - escape_time_ >= escape_timeout_s_)) {
    // A truncated sequence: drop it rather than guess.
    state_ = State::Ground;
    out.push_back(Key::special(KeyKind::Unknown));
  }
  return out;
}

std::string to_string(Action a) {
  switch (a) {
    case Action::Forward: return "forward";
    case Action::ForwardLeft: return "forward_left";
    case Action::ForwardRight: return "forward_right";
    case Action::SpinLeft: return "spin_left";
    case Action::SpinRight: return "spin_right";
    case Action::Stop: return "stop";
    case Action::Quit: return "quit";
  }
  return "unknown";
}

std::optional<Action> action_for(const Key& k) {
  switch (k.kind) {
    case KeyKind::Up: return Action::Forward;
    case KeyKind::Down: return Action::Stop;
    case KeyKind::Left: return Action::SpinLeft;
    case KeyKind::Right: return Action::SpinRight;
    case KeyKind::Escape: return Action::Quit;
    case KeyKind::Unknown: return std::nullopt;
    case KeyKind::Char: break;
  }
  switch (std::tolower(static_cast<unsigned char>(k.ch))) {
    case 'w': return Action::Forward;
    case 'q': return Action::ForwardLeft;
    case 'e': return Action::ForwardRight;
    case 'a': return Action::SpinLeft;
    case 'd': return Action::SpinRight;
    case 's':
    case 'x':
    case ' ': return Action::Stop;
    case 0x03:  // Ctrl-C when ISIG is off
    case 0x04:  // Ctrl-D
      return Action::Quit;
    default: return std::nullopt;
  }
}

const std::vector<KeyBinding>& key_table() {
  static const std::vector<KeyBinding> table = {
      {Action::Forward, "w, Up"},
      {Action::ForwardLeft, "q"},
      {Action::ForwardRight, "e"},
      {Action::SpinLeft, "a, Left"},
      {Action::SpinRight, "d, Right"},
      {Action::Stop, "s, x, Space, Down"},
      {Action::Quit, "Esc, Ctrl-D, Ctrl-C"},
  };
  return table;
}

Velocity velocity_for(Action a, const TeleopParams& p) {
  switch (a) {
    case Action::Forward: return {p.v, 0.0};
    case Action::ForwardLeft: return {p.v, p.turn_omega};
    case Action::ForwardRight: return {p.v, -p.turn_omega};
    case Action::SpinLeft: return {0.0, p.spin_omega};
    case Action::SpinRight: return {0.0, -p.spin_omega};
    case Action::Stop:
    case Action::Quit: return {0.0, 0.0};
  }
  return {};
}

TeleopState::TeleopState(TeleopParams p) : params_(p) {
  if (!std::isfinite(p.v) || !std::isfinite(p.turn_omega) || !std::isfinite(p.spin_omega) ||
      !std::isfinite(p.hold_timeout_s) || p.hold_timeout_s < 0.0)
    throw TeleopError("teleop parameters must be finite and hold_timeout_s >= 0");
}

std::optional<Action> TeleopState::press(const Key& k, double now_s) {
  const auto a = action_for(k);
  if (a) apply(*a, now_s);
  return a;
}

void TeleopState::apply(Action a, double now_s) {
  if (a == Action::Quit) quit_ = true;
  cmd_ = velocity_for(a, params_);
  last_press_ = now_s;
}

Velocity TeleopState::current(double now_s) const {
  if (quit_) return {};
  if (params_.hold_timeout_s > 0.0 && now_s - last_press_ > params_.hold_timeout_s) return {};
  return cmd_;
}

std::string help_text(const TeleopParams& p) {
  std::ostringstream os;
  os << "Keyboard teleop — keys:\n";
  for (const auto& b : key_table()) {
    const Velocity vel = velocity_for(b.action, p);
    char line[160];
    std::snprintf(line, sizeof line, "  %-22s %-14s v=%+.2f m/s  omega=%+.2f rad/s\n", b.keys.c_str(),
                  to_string(b.action).c_str(), vel.v, vel.omega);
    os << line;
  }
  if (p.hold_timeout_s > 0.0)
    os << "Hold the key: the robot stops " << p.hold_timeout_s << " s after the last key press.\n";
  else
    os << "A key sets the command until another key changes it (latched).\n";
  return os.str();
}

Key parse_key_name(std::string_view name) {
  if (name.size() == 1) return Key::character(name[0]);
  std::string n;
  for (char c : name) n.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  for (auto& c : n)
    if (c == '-') c = '_';
  if (n == "forward") return Key::character('w');
  if (n == "forward_left") return Key::character('q');
  if (n == "forward_right") return Key::character('e');
  if (n == "spin_left") return Key::character('a');
  if (n == "spin_right") return Key::character('d');
  if (n == "stop") return Key::character('s');
  if (n == "quit") return Key::special(KeyKind::Escape);
  if (n == "up") return Key::special(KeyKind::Up);
  if (n == "down") return Key::special(KeyKind::Down);
  if (n == "left") return Key::special(KeyKind::Left);
  if (n == "right") return Key::special(KeyKind::Right);
  if (n == "space") return Key::character(' ');
  if (n == "esc" || n == "escape") return Key::special(KeyKind::Escape);
  if (n == "ctrl_c") return Key::character('\x03');
  if (n == "ctrl_d") return Key::character('\x04');
  throw TeleopError("unknown key name '" + std::string(name) +
                    "' (use forward, forward_left, forward_right, spin_left, spin_right, stop, quit, up, "
                    "down, left, right, space, esc, ctrl-c, ctrl-d, a single character, or raw:BYTES)");
}

}  // namespace dichflow::teleop
