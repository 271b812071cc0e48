#include "dichflow/testing.hpp"

#include <unistd.h>

#include <cstdlib>
#include <random>

namespace dichflow::testing {

namespace {

class InjectSource : public Stage {
 public:
  InjectSource(std::shared_ptr<const std::vector<Message>> m, double period) : messages_(std::move(m)), period_(period) {}
  bool produce(ProcessContext& ctx) override {
    if (i_ >= messages_->size()) return false;
    ctx.set_stamp(static_cast<double>(i_) * period_);
    ctx.set_frame(i_);
    const Message& m = (*messages_)[i_++];
    // An injected empty message still makes a frame: emit on the port so the frame exists.
    ctx.emit("out", m);
    return true;
  }

 private:
  std::shared_ptr<const std::vector<Message>> messages_;
  double period_;
  std::size_t i_ = 0;
};

class CollectSink : public Stage {
 public:
  using Store = std::pair<std::mutex*, std::map<std::string, std::vector<Collected>>*>;
  explicit CollectSink(Store s) : store_(s) {}
  void configure(const Config& c) override { name_ = c.name(); }
  void process(ProcessContext& ctx) override {
    std::lock_guard lk(*store_.first);
    (*store_.second)[name_].push_back({ctx.header(), ctx.input("in")});
  }

 private:
  Store store_;
  std::string name_;
};

}  // namespace

TempDir::TempDir(const std::string& prefix) {
  std::random_device rd;
  path_ = std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(::getpid()) + "_" + std::to_string(rd()) + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

GraphHarness::GraphHarness(bool default_search_path) : engine_(default_search_path) {}

void GraphHarness::add_source(const std::string& type, const MessageType* t, std::vector<Message> messages, double period) {
  auto shared = std::make_shared<const std::vector<Message>>(std::move(messages));
  StageSpec spec(type, "test source injecting " + std::to_string(shared->size()) + " messages of " + std::string(t->name));
  spec.source();
  spec.add_output({"out", t, "injected messages"});
  spec.factory([shared, period] { return std::unique_ptr<Stage>(new InjectSource(shared, period)); });
  engine_.add_stage(std::move(spec), "(test harness)");
}

void GraphHarness::add_sink(const std::string& type, const MessageType* t) {
  StageSpec spec(type, std::string("test sink collecting ") + (t ? std::string(t->name) : std::string("any")) + " messages");
  spec.sink();
  spec.add_input({"in", t, "collected messages", /*optional=*/false, /*sampled=*/false});
  auto store = store_;
  spec.factory([store] { return std::unique_ptr<Stage>(new CollectSink({&store->mu, &store->by_stage})); });
  engine_.add_stage(std::move(spec), "(test harness)");
}

RunResult GraphHarness::run_string(const std::string& yaml, const std::vector<Override>& overrides, const RunOptions& options) {
  {
    std::lock_guard lk(store_->mu);
    store_->by_stage.clear();
  }
  Graph g = engine_.load_string(yaml, overrides);
  return g.run(options);
}

RunResult GraphHarness::run_file(const std::string& file, const std::vector<Override>& overrides, const RunOptions& options) {
  {
    std::lock_guard lk(store_->mu);
    store_->by_stage.clear();
  }
  Graph g = engine_.load_file(file, overrides);
  return g.run(options);
}

std::vector<Collected> GraphHarness::collected_messages(const std::string& stage) const {
  std::lock_guard lk(store_->mu);
  auto it = store_->by_stage.find(stage);
  return it == store_->by_stage.end() ? std::vector<Collected>{} : it->second;
}

std::vector<std::uint64_t> GraphHarness::collected_frames(const std::string& stage) const {
  std::vector<std::uint64_t> out;
  for (auto& c : collected_messages(stage)) out.push_back(c.header.frame);
  return out;
}

double time_scale() {
  const char* text = std::getenv("DICHFLOW_TEST_TIME_SCALE");
  if (!text || !*text) return 1.0;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  return end && *end == '\0' && v >= 1.0 && v <= 1000.0 ? v : 1.0;
}

}  // namespace dichflow::testing
