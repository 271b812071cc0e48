#include "dichflow/teleop/script.hpp"

#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

namespace dichflow::teleop {

namespace {

[[noreturn]] void fail(int line, const std::string& what) {
  throw TeleopError("key script line " + std::to_string(line) + ": " + what);
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

std::string unescape(const std::string& s, int line) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '\\') {
      out.push_back(s[i]);
      continue;
    }
    if (++i >= s.size()) fail(line, "dangling '\\' in raw bytes");
    switch (s[i]) {
      case 'e': out.push_back('\x1b'); break;
      case 's': out.push_back(' '); break;
      case 't': out.push_back('\t'); break;
      case 'n': out.push_back('\n'); break;
      case '\\': out.push_back('\\'); break;
      case 'x': {
        const int hi = i + 1 < s.size() ? hex_value(s[i + 1]) : -1;
        const int lo = i + 2 < s.size() ? hex_value(s[i + 2]) : -1;
        if (hi < 0 || lo < 0) fail(line, "\\x needs two hex digits");
        out.push_back(static_cast<char>(hi * 16 + lo));
        i += 2;
        break;
      }
      default: fail(line, std::string("unknown escape '\\") + s[i] + "' (use \\e \\xHH \\s \\t \\n \\\\)");
    }
  }
  return out;
}

std::vector<Key> decode_raw(const std::string& bytes) {
  KeyDecoder decoder;
  std::vector<Key> keys;
  for (unsigned char b : bytes) {
    auto k = decoder.feed(b, 0.0);
    keys.insert(keys.end(), k.begin(), k.end());
  }
  auto k = decoder.flush(0.0, /*force=*/true);  // a trailing ESC is a lone Escape
  keys.insert(keys.end(), k.begin(), k.end());
  return keys;
}

}  // namespace

Script parse_script(std::istream& in) {
  Script script;
  std::string text;
  int line = 0;
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::istringstream ls(text);
    std::string token;
    if (!(ls >> token) || token[0] == '#') continue;
    ScriptStep step;
    step.line = line;
    if (token.rfind("raw:", 0) == 0) {
      const std::string bytes = unescape(token.substr(4), line);
      if (bytes.empty()) fail(line, "raw: needs at least one byte");
      step.keys = decode_raw(bytes);
    } else {
      try {
        step.keys.push_back(parse_key_name(token));
      } catch (const TeleopError& e) {
        fail(line, e.what());
      }
    }
    std::string hold;
    if (ls >> hold) {
      std::size_t used = 0;
      double h = 0.0;
      try {
        h = std::stod(hold, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != hold.size() || !std::isfinite(h) || h < 0.0)
        fail(line, "hold duration '" + hold + "' is not a number of seconds >= 0");
      step.hold_s = h;
    }
    std::string extra;
    if (ls >> extra) fail(line, "unexpected '" + extra + "' (expected: TOKEN [HOLD_SECONDS])");
    script.push_back(std::move(step));
  }
  return script;
}

Script parse_script_text(const std::string& text) {
  std::istringstream in(text);
  return parse_script(in);
}

Script parse_script_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw TeleopError("cannot open key script '" + path + "'");
  return parse_script(in);
}

std::vector<TimedKey> script_timeline(const Script& s) {
  std::vector<TimedKey> out;
  double t = 0.0;
  for (const auto& step : s) {
    for (const auto& k : step.keys) out.push_back(TimedKey{t, k});
    t += step.hold_s;
  }
  return out;
}

double script_duration(const Script& s) {
  double t = 0.0;
  for (const auto& step : s) t += step.hold_s;
  return t;
}

ScriptedKeySource::ScriptedKeySource(Script script, double time_scale)
    : timeline_(script_timeline(script)), end_s_(script_duration(script)), time_scale_(time_scale) {
  if (!(time_scale > 0.0) || !std::isfinite(time_scale)) throw TeleopError("script time_scale must be > 0");
}

bool ScriptedKeySource::finished() const { return done_; }

std::vector<Key> ScriptedKeySource::poll(std::chrono::milliseconds timeout) {
  using clock = std::chrono::steady_clock;
  std::vector<Key> keys;
  if (done_) return keys;
  if (!started_) {
    started_ = true;
    start_ = clock::now();
  }
  if (timeout > kMaxPollWait) timeout = kMaxPollWait;
  if (timeout < std::chrono::milliseconds::zero()) timeout = std::chrono::milliseconds::zero();
  const auto at = [&](double t_s) {
    return start_ + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(t_s * time_scale_));
  };
  const auto deadline = clock::now() + timeout;
  const auto next_time = next_ < timeline_.size() ? at(timeline_[next_].t_s) : at(end_s_);
  if (next_time > clock::now()) std::this_thread::sleep_until(std::min(next_time, deadline));
  const auto now = clock::now();
  while (next_ < timeline_.size() && at(timeline_[next_].t_s) <= now) keys.push_back(timeline_[next_++].key);
  if (next_ >= timeline_.size() && at(end_s_) <= now) done_ = true;
  return keys;
}

}  // namespace dichflow::teleop
