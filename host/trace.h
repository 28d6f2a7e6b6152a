// The timeline recorder: spans (name, category, track, start, end) from every
// CPU thread and from the device queue. Off by default; off, recording is
// one untaken branch. Each thread writes only its own buffer, registered
// once; collect() runs when no step is in flight.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace hetsim {

// What a span is, for the picture's colours and the summary.
enum class SpanKind { cpu, device, copy, wait };
const char* span_kind_name(SpanKind kind);

struct Span {
  const char* name;  // a string literal
  SpanKind kind;
  int track;               // index into Trace::tracks()
  std::int64_t start_ns;   // host steady clock
  std::int64_t end_ns;
  std::int64_t enqueue_ns = 0;   // device spans: host time just before the enqueue
  std::int64_t complete_ns = 0;  // device spans: host time the completion was seen
};

inline std::int64_t trace_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

class Trace {
 public:
  static Trace& instance();
  bool enabled() const { return enabled_.load(std::memory_order_relaxed); }
  void set_enabled(bool on) { enabled_.store(on, std::memory_order_relaxed); }

  // Names the calling thread's track ("main", "control", ...); threads that
  // record without a name become "pool worker N".
  void name_this_thread(const std::string& name);
  void record(const char* name, SpanKind kind, std::int64_t start_ns, std::int64_t end_ns);
  // A device command's span, already on the host clock, on the device track.
  void record_device(const Span& span);

  // Every span recorded since the last collect(), and clears them. Not while
  // other threads record.
  std::vector<Span> collect();
  std::vector<std::string> tracks() const;
  int device_track();

 private:
  struct ThreadBuffer {
    int track;
    std::vector<Span> spans;
  };
  ThreadBuffer& this_thread_buffer();
  int add_track(const std::string& name);

  std::atomic<bool> enabled_{false};
  mutable std::mutex mutex_;  // guards the registry, not the per-thread spans
  std::vector<std::string> track_names_;
  std::vector<std::unique_ptr<ThreadBuffer>> buffers_;
  std::vector<Span> device_spans_;
  int device_track_ = -1;
  int workers_ = 0;
};

// Records a span for the enclosing scope when tracing is on.
class ScopedSpan {
 public:
  ScopedSpan(const char* name, SpanKind kind)
      : name_(name), kind_(kind), start_(Trace::instance().enabled() ? trace_now_ns() : -1) {}
  ~ScopedSpan() {
    if (start_ >= 0) Trace::instance().record(name_, kind_, start_, trace_now_ns());
  }
  ScopedSpan(const ScopedSpan&) = delete;
  ScopedSpan& operator=(const ScopedSpan&) = delete;

 private:
  const char* name_;
  SpanKind kind_;
  std::int64_t start_;
};

}  // namespace hetsim
