#include "host/trace.h"

namespace hetsim {

const char* span_kind_name(SpanKind kind) {
  switch (kind) {
    case SpanKind::cpu: return "cpu";
    case SpanKind::device: return "device";
    case SpanKind::copy: return "copy";
    case SpanKind::wait: return "wait";
  }
  return "?";
}

Trace& Trace::instance() {
  static Trace trace;
  return trace;
}

int Trace::add_track(const std::string& name) {
  track_names_.push_back(name);
  return int(track_names_.size()) - 1;
}

Trace::ThreadBuffer& Trace::this_thread_buffer() {
  // The Trace owns every buffer (a thread's spans outlive the thread until
  // collect()); the thread keeps only a pointer. The Trace is a
  // function-static, destroyed after the threads that record into it.
  thread_local ThreadBuffer* buffer = nullptr;
  if (!buffer) {
    std::lock_guard<std::mutex> lock(mutex_);
    buffers_.push_back(std::make_unique<ThreadBuffer>(
        ThreadBuffer{add_track("pool worker " + std::to_string(++workers_)), {}}));
    buffer = buffers_.back().get();
  }
  return *buffer;
}

void Trace::name_this_thread(const std::string& name) {
  ThreadBuffer& buffer = this_thread_buffer();
  std::lock_guard<std::mutex> lock(mutex_);
  track_names_[std::size_t(buffer.track)] = name;
}

void Trace::record(const char* name, SpanKind kind, std::int64_t start_ns, std::int64_t end_ns) {
  ThreadBuffer& buffer = this_thread_buffer();
  buffer.spans.push_back({name, kind, buffer.track, start_ns, end_ns});
}

int Trace::device_track() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (device_track_ < 0) device_track_ = add_track("device queue");
  return device_track_;
}

void Trace::record_device(const Span& span) {
  std::lock_guard<std::mutex> lock(mutex_);
  device_spans_.push_back(span);
}

std::vector<Span> Trace::collect() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Span> all;
  for (const std::unique_ptr<ThreadBuffer>& b : buffers_) {
    all.insert(all.end(), b->spans.begin(), b->spans.end());
    b->spans.clear();
  }
  all.insert(all.end(), device_spans_.begin(), device_spans_.end());
  device_spans_.clear();
  return all;
}

std::vector<std::string> Trace::tracks() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return track_names_;
}

}  // namespace hetsim
