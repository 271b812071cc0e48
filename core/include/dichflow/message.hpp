// Messages: real C++ types travelling between stages, type-erased on the wire and checked on both ends.
//
// A message type is any copyable or movable C++ type with a MessageTraits specialisation giving it a stable,
// globally unique name (the name, not typeid, identifies a type across plugins loaded with RTLD_LOCAL):
//
//   struct VelocityCommand { double v = 0, omega = 0; };
//   template <> struct dichflow::MessageTraits<VelocityCommand> {
//     static constexpr std::string_view name = "dichflow.VelocityCommand";
//     static void fields(dichflow::FieldSink& f, const VelocityCommand& m) { f("v", m.v); f("omega", m.omega); }
//   };
//
// `fields` is optional; when present, generic stages (CSV writers, golden-file test sinks) can print any
// stream of that type without knowing it.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

namespace dichflow {

// Receives the named scalar fields of a message, in a fixed order.
class FieldSink {
 public:
  virtual ~FieldSink() = default;
  virtual void number(std::string_view name, double value) = 0;
  virtual void integer(std::string_view name, std::int64_t value) = 0;
  virtual void text(std::string_view name, std::string_view value) = 0;

  void operator()(std::string_view name, double v) { number(name, v); }
  void operator()(std::string_view name, float v) { number(name, v); }
  void operator()(std::string_view name, bool v) { integer(name, v ? 1 : 0); }
  void operator()(std::string_view name, std::string_view v) { text(name, v); }
  void operator()(std::string_view name, const std::string& v) { text(name, v); }
  void operator()(std::string_view name, const char* v) { text(name, v); }
  template <class I>
    requires(std::is_integral_v<I> && !std::is_same_v<I, bool>)
  void operator()(std::string_view name, I v) { integer(name, static_cast<std::int64_t>(v)); }
};

template <class T>
struct MessageTraits;  // specialise for every message type: static constexpr std::string_view name = "...";

// Run-time description of a message type. One instance per type per shared library; compare by name.
struct MessageType {
  std::string_view name;
  void (*fields)(FieldSink&, const void*) = nullptr;  // null when the type declares no fields
};

template <class T>
concept HasMessageFields = requires(FieldSink& s, const T& t) { MessageTraits<T>::fields(s, t); };

template <class T>
const MessageType* message_type() {
  static const MessageType type{MessageTraits<T>::name, [] {
                                  if constexpr (HasMessageFields<T>)
                                    return +[](FieldSink& s, const void* p) {
                                      MessageTraits<T>::fields(s, *static_cast<const T*>(p));
                                    };
                                  else
                                    return static_cast<void (*)(FieldSink&, const void*)>(nullptr);
                                }()};
  return &type;
}

inline bool same_type(const MessageType* a, const MessageType* b) {
  return a == b || (a && b && a->name == b->name);
}

// Thrown when a message is read as a type other than the one it holds.
class MessageTypeError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

// An immutable, shared message. Empty means "no result for this frame".
class Message {
 public:
  Message() = default;

  template <class T>
  static Message make(T value) {
    Message m;
    m.type_ = message_type<std::decay_t<T>>();
    m.data_ = std::make_shared<const std::decay_t<T>>(std::move(value));
    return m;
  }
  template <class T>
  static Message share(std::shared_ptr<const T> value) {
    Message m;
    m.type_ = message_type<T>();
    m.data_ = std::move(value);
    return m;
  }

  bool empty() const { return data_ == nullptr; }
  explicit operator bool() const { return !empty(); }
  const MessageType* type() const { return type_; }
  std::string_view type_name() const { return type_ ? type_->name : std::string_view("(empty)"); }
  const void* raw() const { return data_.get(); }

  template <class T>
  bool holds() const { return !empty() && same_type(type_, message_type<T>()); }

  // Checked access: throws MessageTypeError naming both types when the message holds another type.
  template <class T>
  const T& get() const {
    if (empty()) throw MessageTypeError("read of an empty message as " + std::string(MessageTraits<T>::name));
    if (!same_type(type_, message_type<T>()))
      throw MessageTypeError("message holds " + std::string(type_->name) + ", read as " +
                             std::string(MessageTraits<T>::name));
    return *static_cast<const T*>(data_.get());
  }
  template <class T>
  std::shared_ptr<const T> shared() const {
    (void)get<T>();
    return std::static_pointer_cast<const T>(data_);
  }

 private:
  const MessageType* type_ = nullptr;
  std::shared_ptr<const void> data_;
};

// What every message carries besides its payload. Frame numbers increase strictly along a source's stream;
// stages with several inputs join them by frame number.
struct Header {
  std::uint64_t frame = 0;                      // frame number assigned by the source
  double stamp = 0.0;                           // seconds (recorded or capture time)
  std::uint32_t source = 0;                     // index of the source stage that produced this frame
  std::chrono::steady_clock::time_point origin; // wall time when the source emitted it (for latency)
};

}  // namespace dichflow
