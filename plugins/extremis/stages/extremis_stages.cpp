// The `extremis` plugin: the thesis' input degradations (5.3) as image transforms over extremis_core.
#include <dichflow/msgs/image.hpp>
#include <dichflow/plugin.hpp>

#include "dichflow/extremis/extremis.hpp"

namespace {

using dichflow::Config;
using dichflow::ProcessContext;
using dichflow::StageSpec;
namespace msgs = dichflow::msgs;
namespace ex = dichflow::extremis;

class Contrast : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("extremis.contrast", "Contrast reduction, thesis Eq. 5.1: I' = I - c (I - mean(I)), mean over the whole image");
    s.transform().concurrent()
        .input<msgs::Image>("image", "frames to degrade")
        .output<msgs::Image>("image", "degraded frames (same size, type, frame number and stamp)");
    s.required<double>("c", "contrast reduction ratio: 0 = unchanged, 1 = flat (every pixel the mean)").range(0, 1);
    s.param<std::string>("mode", "per_channel",
                         "per_channel: each channel with its own mean (grey images: exactly Eq. 5.1); luminance: Eq. 5.1 on Y of YCrCb, "
                         "chroma untouched (8-bit BGR only)")
        .choices({"per_channel", "luminance"});
    return s;
  }
  void configure(const Config& cfg) override {
    c_ = cfg.get<double>("c");
    mode_ = cfg.get<std::string>("mode") == "luminance" ? ex::ContrastMode::Luminance : ex::ContrastMode::PerChannel;
  }
  void process(ProcessContext& ctx) override {
    const auto& in = ctx.in<msgs::Image>("image");
    ctx.out("image", msgs::Image{ex::reduce_contrast(in.image, c_, mode_), in.frame, in.stamp});
  }

 private:
  double c_ = 0;
  ex::ContrastMode mode_ = ex::ContrastMode::PerChannel;
};

class Occlusion : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("extremis.occlusion",
                "Occlusion, thesis 5.3.2: a centred vertical band, round(w * width) px wide over the full height, replaced by uniform noise");
    s.transform().concurrent()
        .input<msgs::Image>("image", "frames to degrade")
        .output<msgs::Image>("image", "occluded frames (same size, type, frame number and stamp)");
    s.required<double>("w", "band width as a fraction of the image width").range(0, 1);
    s.param<std::int64_t>("seed", 0, "noise seed (SplitMix64; the same seed gives the same pixels on every platform)").min(0);
    s.param<std::string>("mode", "static",
                         "static: one noise pattern for the whole stream (removes information); per_frame: a new pattern per frame, from "
                         "seed and frame number (the band flickers, adding spurious differences)")
        .choices({"static", "per_frame"});
    return s;
  }
  void configure(const Config& cfg) override {
    occluder_ = std::make_unique<ex::Occluder>(cfg.get<double>("w"), static_cast<std::uint64_t>(cfg.get<std::int64_t>("seed")),
                                               cfg.get<std::string>("mode") == "per_frame" ? ex::OcclusionNoise::PerFrame
                                                                                         : ex::OcclusionNoise::Static);
  }
  void process(ProcessContext& ctx) override {
    const auto& in = ctx.in<msgs::Image>("image");
    // Occluder::apply is const and pure, so concurrent frames are safe.
    ctx.out("image", msgs::Image{occluder_->apply(in.image, static_cast<std::int64_t>(ctx.header().frame)), in.frame, in.stamp});
  }

 private:
  std::unique_ptr<ex::Occluder> occluder_;
};

}  // namespace

DICHFLOW_PLUGIN(registry, "extremis", "1.0.0", "Input degradations of the thesis' extremis experiments: contrast reduction, occlusion") {
  registry.stage<Contrast>();
  registry.stage<Occlusion>();
}
