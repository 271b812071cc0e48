// Graph-level testing: run a graph (file or string) with sources that inject messages you give and sinks
// that collect what arrives, like MediaPipe's CalculatorRunner or GStreamer's GstHarness.
//
//   dichflow::testing::GraphHarness h;                       // loads plugins from the default search path
//   h.source<msgs::Scalar>("test.inject", {{1.0}, {2.0}});     // a source type emitting these, frames 0, 1
//   h.sink<msgs::Scalar>("test.collect");                    // a sink type collecting what arrives
//   auto result = h.run_string(R"(
//     stages:
//       in:  {type: test.inject}
//       dbl: {type: test.work, params: {factor: 2}}
//       out: {type: test.collect}
//     connections: [in.out -> dbl.value, dbl.value -> out.in]
//   )");
//   EXPECT_EQ(h.collected<msgs::Scalar>("out").size(), 2u);
#pragma once

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "dichflow/engine.hpp"

namespace dichflow::testing {

struct Collected {
  Header header;
  Message message;
};

// A fresh directory under the system temp dir, removed with everything in it when the object goes.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "dichflow_test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

class GraphHarness {
 public:
  explicit GraphHarness(bool default_search_path = true);

  Engine& engine() { return engine_; }

  // Registers a source stage type with one output `out` emitting `messages` as frames 0..n-1 (stamps at
  // `period` seconds). An empty optional element emits "no result" for that frame.
  template <class T>
  void source(const std::string& type, std::vector<T> messages, double period = 1.0 / 30) {
    std::vector<Message> m;
    for (auto& x : messages) m.push_back(Message::make<T>(std::move(x)));
    add_source(type, message_type<T>(), std::move(m), period);
  }
  // Registers a sink stage type with one input `in` that records every message (and its header) under the
  // stage's name in the graph.
  template <class T>
  void sink(const std::string& type) { add_sink(type, message_type<T>()); }
  void sink_any(const std::string& type) { add_sink(type, nullptr); }

  RunResult run_string(const std::string& yaml, const std::vector<Override>& overrides = {}, const RunOptions& options = {});
  RunResult run_file(const std::string& file, const std::vector<Override>& overrides = {}, const RunOptions& options = {});

  std::vector<Collected> collected_messages(const std::string& stage) const;
  template <class T>
  std::vector<T> collected(const std::string& stage) const {
    std::vector<T> out;
    for (auto& c : collected_messages(stage)) out.push_back(c.message.get<T>());
    return out;
  }
  std::vector<std::uint64_t> collected_frames(const std::string& stage) const;

 private:
  void add_source(const std::string& type, const MessageType* t, std::vector<Message> messages, double period);
  void add_sink(const std::string& type, const MessageType* t);

  struct Store {
    std::mutex mu;
    std::map<std::string, std::vector<Collected>> by_stage;
  };
  Engine engine_;
  std::shared_ptr<Store> store_ = std::make_shared<Store>();
};

// The factor for a test's wall-clock bounds (a stop within 50 ms, 11 frames in 150 ms): the environment variable
// DICHFLOW_TEST_TIME_SCALE, default 1. Builds that run several times slower set it (the sanitizer pass: 4), so
// their tests keep checking what they check, with bounds that hold at their speed. 1 when unset or not a number >= 1.
double time_scale();
template <class Duration>
Duration scaled(Duration d) {
  return std::chrono::duration_cast<Duration>(d * time_scale());
}

}  // namespace dichflow::testing
