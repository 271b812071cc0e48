// A stage of an out-of-tree plugin reading what the DICH plugin emits: <dich/messages.hpp> from the SDK
// (target dichflow::dich).
#include <dich/messages.hpp>
#include <dichflow/plugin.hpp>

#include <iostream>
#include <stdexcept>
#include <string>

class DifferenceCounter : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("hello_dich.differences", "Counts DICH difference images and prints their frame ranges");
    s.sink().input<dich::msg::Difference>("difference", "dich.difference_image's output");
    s.param<std::int64_t>("min", 1, "fewer difference images than this fail the run").min(0);
    return s;
  }
  void configure(const dichflow::Config& c) override { min_ = c.get<int>("min"); }
  void process(dichflow::ProcessContext& ctx) override {
    const auto& d = ctx.in<dich::msg::Difference>("difference");
    std::cout << "difference image " << d.j.index << ": frames " << d.j.first_frame << "-" << d.j.last_frame << ", " << d.j.image.cols
              << "x" << d.j.image.rows << "\n";
    ++count_;
  }
  void stop() override {
    std::cout << count_ << " difference images\n";
    if (count_ < min_) throw std::runtime_error("expected at least " + std::to_string(min_) + " difference images, got " + std::to_string(count_));
  }

 private:
  int min_ = 1, count_ = 0;
};

DICHFLOW_PLUGIN(registry, "hello_dich", "1.0.0", "Example out-of-tree plugin reading DICH messages") {
  registry.stage<DifferenceCounter>();
}
