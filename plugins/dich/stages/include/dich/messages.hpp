// Messages of the DICH plugin, for graphs and for other plugins that consume DICH results.
// Units: indices count difference images (J's); camera frame numbers are given alongside; shift in J pixels,
// positive = repeat content lies to the right of the teach content.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <dichflow/message.hpp>

#include "dich/aroi.hpp"
#include "dich/difference_image.hpp"
#include "dich/pairing.hpp"
#include "dich/shift.hpp"

namespace dich::msg {

struct Difference {
  dich::DifferenceImage j;
  std::string params;        // DifferenceParams::describe() that made it: checked against the teach memory
  int camera_width = 0, camera_height = 0;
};

struct Arois {
  std::shared_ptr<const Difference> difference;
  std::vector<dich::Aroi> arois;
  dich::AroiParams params;   // the pairing stage extracts the same features with these
};

struct Pairing {
  dich::PairingResult result;
  std::shared_ptr<const Difference> repeat;
  std::int64_t teach_count = 0;
};

struct Shift {
  dich::ShiftResult result;
  std::uint64_t repeat_index = 0;
  std::int64_t teach_index = -1;
};

}  // namespace dich::msg

template <>
struct dichflow::MessageTraits<dich::msg::Difference> {
  static constexpr std::string_view name = "dich.DifferenceImage";
  static void fields(FieldSink& f, const dich::msg::Difference& m) {
    f("index", m.j.index);
    f("first_frame", m.j.first_frame);
    f("last_frame", m.j.last_frame);
    f("first_stamp", m.j.first_stamp);
    f("last_stamp", m.j.last_stamp);
  }
};
template <>
struct dichflow::MessageTraits<dich::msg::Arois> {
  static constexpr std::string_view name = "dich.Arois";
  static void fields(FieldSink& f, const dich::msg::Arois& m) {
    f("index", m.difference ? m.difference->j.index : 0);
    f("count", m.arois.size());
  }
};
template <>
struct dichflow::MessageTraits<dich::msg::Pairing> {
  static constexpr std::string_view name = "dich.Pairing";
  static void fields(FieldSink& f, const dich::msg::Pairing& m) {
    const auto& r = m.result;
    f("repeat_index", r.repeat_index);
    f("repeat_first_frame", m.repeat ? m.repeat->j.first_frame : 0);
    f("repeat_last_frame", m.repeat ? m.repeat->j.last_frame : 0);
    f("teach_index", r.teach_index);
    f("teach_first_frame", r.localized ? static_cast<std::int64_t>(r.teach.first_frame) : -1);
    f("teach_last_frame", r.localized ? static_cast<std::int64_t>(r.teach.last_frame) : -1);
    f("m", r.m);
    f("b", r.b);
    f("confidence", r.confidence);
    f("status", dich::to_string(r.status));
    f("lost", r.lost);
    // The immediate RANSAC fit (m_h, b_h of Eq. 3.12-3.13) before smoothing, and its support.
    f("fit_ok", r.fit_ok);
    f("m_fit", r.m_fit);
    f("b_fit", r.b_fit);
    f("inlier_columns", r.inlier_columns);
    f("neighbourhood_dx", r.neighbourhood_dx);
    f("evidence", r.evidence);
    f("weak_evidence", r.weak_evidence);
  }
};
template <>
struct dichflow::MessageTraits<dich::msg::Shift> {
  static constexpr std::string_view name = "dich.Shift";
  static void fields(FieldSink& f, const dich::msg::Shift& m) {
    f("repeat_index", m.repeat_index);
    f("teach_index", m.teach_index);
    f("shift_px", m.result.h);
    f("valid", m.result.valid);
  }
};
