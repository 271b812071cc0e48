// Two tiny stages: a greeting source and a sink that checks it received every greeting.
#include <dichflow/log.hpp>
#include <dichflow/msgs/robot.hpp>
#include <dichflow/plugin.hpp>

#include <iostream>
#include <string>

struct Greeting {
  std::string text;
  int number = 0;
};
template <>
struct dichflow::MessageTraits<Greeting> {
  static constexpr std::string_view name = "hello.Greeting";
  static void fields(FieldSink& f, const Greeting& g) {
    f("text", g.text);
    f("number", g.number);
  }
};

class Greeter : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("hello.greeter", "Emits `count` greetings");
    s.source().output<Greeting>("greeting", "a numbered greeting");
    s.param<std::string>("text", "hello", "what to say");
    s.param<std::int64_t>("count", 3, "how many greetings").range(1, 1000);
    return s;
  }
  void configure(const dichflow::Config& c) override {
    text_ = c.get<std::string>("text");
    count_ = c.get<int>("count");
  }
  bool produce(dichflow::ProcessContext& ctx) override {
    if (n_ >= count_) return false;
    ctx.out("greeting", Greeting{text_, n_++});
    return true;
  }

 private:
  std::string text_;
  int count_ = 3, n_ = 0;
};

class Listener : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("hello.listener", "Prints greetings; fails at stop() unless `expect` of them arrived");
    s.sink().input<Greeting>("greeting", "greetings to print");
    s.param<std::int64_t>("expect", 3, "number of greetings expected").min(0);
    return s;
  }
  void configure(const dichflow::Config& c) override { expect_ = c.get<int>("expect"); }
  void process(dichflow::ProcessContext& ctx) override {
    const auto& g = ctx.in<Greeting>("greeting");
    std::cout << g.text << " #" << g.number << "\n";
    ++received_;
  }
  void stop() override {
    if (received_ != expect_)
      throw std::runtime_error("expected " + std::to_string(expect_) + " greetings, got " + std::to_string(received_));
  }

 private:
  int expect_ = 3, received_ = 0;
};

DICHFLOW_PLUGIN(registry, "hello", "1.0.0", "Example out-of-tree plugin") {
  registry.stage<Greeter>();
  registry.stage<Listener>();
}
