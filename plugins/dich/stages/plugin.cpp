#include <dichflow/plugin.hpp>

#include "localization_stages.hpp"
#include "report_sink.hpp"
#include "teach_cache_sink.hpp"
#include "teach_memory_resource.hpp"

DICHFLOW_PLUGIN(registry, "dich", "1.0.0",
                "DICH visual localization along a taught route: difference images, aROIs, pairing, shift, teach memory, reports") {
  registry.resource<dich::stages::TeachMemoryResource>();
  registry.stage<dich::stages::DifferenceStage>();
  registry.stage<dich::stages::AroiStage>();
  registry.stage<dich::stages::PairingStage>();
  registry.stage<dich::stages::ShiftStage>();
  registry.stage<dich::stages::ReportSink>();
  registry.stage<dich::stages::DifferenceViewStage>();
  registry.stage<dich::stages::TeachCacheSink>();
}
