// steering.shift_peak: replaces the shift of each DICH localisation estimate by the peak of the shift
// likelihood the estimate came from (see likelihood_peak in steering.hpp for why).
#include <dich/messages.hpp>
#include <dichflow/plugin.hpp>

#include "dichflow/steering/steering.hpp"
#include "shift_peak_stage.hpp"
#include "steering/estimate_msg.hpp"

namespace dichflow::steering::stages {

namespace {

using dichflow::msgs::LocalizationEstimate;

class ShiftPeak : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("steering.shift_peak",
                          "Closed-loop shift: the estimate's shift replaced by the peak (argmax, refined) of dich.shift's summed likelihood "
                          "instead of Eq. 3.17's weighted mean around the previous shift, which can stick to a local maximum while the robot turns");
    s.transform()
        .input<LocalizationEstimate>("estimate", "dich.shift's estimate (one per difference image)")
        .optional_input<dich::msg::Shift>("shift", "dich.shift's shift of the same difference image (absent while not localized)")
        .output<LocalizationEstimate>("estimate", "the same estimate with shift_px at the likelihood peak (unchanged when lost, "
                                                  "without a shift, or when the likelihood has no positive value)");
    s.param<std::int64_t>("search", 0, "argmax over |h| <= this (0 = the whole likelihood vector)").range(0, 100000).unit("px");
    s.param<std::int64_t>("refine", 6, "weighted mean of the likelihood over argmax +- this (0 = the argmax itself)").range(0, 100000).unit("px");
    return s;
  }
  void configure(const dichflow::Config& c) override {
    search_ = static_cast<int>(c.get<std::int64_t>("search"));
    refine_ = static_cast<int>(c.get<std::int64_t>("refine"));
  }
  void process(dichflow::ProcessContext& ctx) override {
    LocalizationEstimate e = ctx.in<LocalizationEstimate>("estimate");
    if (const auto* s = ctx.maybe<dich::msg::Shift>("shift"); s && !e.lost && !s->result.likelihood.empty()) {
      if (auto h = likelihood_peak(s->result.likelihood, s->result.max_shift, search_, refine_)) e.shift_px = *h;
    }
    ctx.out("estimate", e);
  }

 private:
  int search_ = 0, refine_ = 6;
};

}  // namespace

void register_shift_peak(dichflow::PluginRegistrar& r) { r.stage<ShiftPeak>(); }

}  // namespace dichflow::steering::stages
