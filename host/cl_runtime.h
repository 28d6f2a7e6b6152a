// OpenCL platform and device discovery, device selection and program
// building with readable errors.
#pragma once

#include <CL/opencl.hpp>
#include <cstddef>
#include <string>
#include <vector>

#include "host/trace.h"

namespace hetsim {

struct DeviceInfo {
  int index = 0;  // position in list_devices(), across platforms
  std::string platform;
  std::string name;
  std::string type;  // "gpu", "cpu", "accelerator", "other"
  unsigned compute_units = 0;
  std::string opencl_c_version;
  bool unified_memory = false;  // CL_DEVICE_HOST_UNIFIED_MEMORY
  std::string svm;              // "none", or the SVM capabilities, e.g. "coarse-grain buffer"
  unsigned long long global_memory = 0;
  unsigned long long max_allocation = 0;
  bool correctly_rounded_sqrt = false;  // needed for bit-identical results with the host
  cl::Device device;
};

// Every device of every platform. Throws DeviceError when there is no
// platform, with what to install.
std::vector<DeviceInfo> list_devices();

// selector: "" (then $HETSIM_DEVICE, then the first GPU, else the first CPU),
// an index into list_devices(), a type ("gpu", "cpu", "accelerator"), or a
// case-insensitive substring of the device or platform name.
DeviceInfo select_device(const std::string& selector);

// Builds an embedded kernel file for one device. A build failure throws
// DeviceError with the file, the device and the full build log.
cl::Program build_program(const cl::Context& context, const DeviceInfo& device,
                          const std::string& kernel_file);
// The same for source text given directly (kernel_file names it in errors).
cl::Program build_program_source(const cl::Context& context, const DeviceInfo& device,
                                 const std::string& kernel_file, const std::string& source);

// The embedded source of a file in cl/ (generated at build time).
const char* embedded_kernel_source(const std::string& name);

// Launch sizes: n rounded up to a multiple of the work-group size (global
// sizes must be multiples of it: no non-uniform work-groups on PoCL), and the
// largest power of two up to `wanted` that the device allows as one.
std::size_t round_up(std::size_t n, std::size_t group);
std::size_t pick_group_size(const cl::Device& device, std::size_t wanted);

// A device-only read-write buffer of `bytes`, at least 4 (OpenCL has no empty
// buffers).
cl::Buffer device_buffer(const cl::Context& context, std::size_t bytes);

// Every device command of a step, by name. With profiling on, the queue's
// events give each command's device start and end; with HETSIM_CL_SYNC=1 the
// queue is finished after each command, so a failure points at its launch.
class LaunchLog {
 public:
  struct Timing {
    const char* name;
    double ms;  // device execution time (CL_PROFILING_COMMAND_START..END)
  };
  LaunchLog(cl::CommandQueue queue, bool profiling);
  bool profiling() const { return profiling_; }
  // The queue's other commands, through launch(). A non-blocking write reads
  // `host` later, and a non-blocking read fills it later: it must outlive the
  // command. The kind is SpanKind::device unless given: the parameters,
  // walls, bodies and status words every mode writes and reads each step;
  // SpanKind::copy is for the copy mode's transfers of the particles (the
  // ones the shared mode maps in place instead).
  cl::Event write(const char* name, const cl::Buffer& buffer, bool blocking, std::size_t offset, std::size_t bytes,
                  const void* host, SpanKind kind = SpanKind::device);
  cl::Event read(const char* name, const cl::Buffer& buffer, bool blocking, std::size_t offset, std::size_t bytes,
                 void* host, SpanKind kind = SpanKind::device);
  template <class T>
  cl::Event fill(const char* name, const cl::Buffer& buffer, T pattern, std::size_t offset, std::size_t bytes) {
    return launch(name, [&] {
      cl::Event filled;
      queue_.enqueueFillBuffer(buffer, pattern, offset, bytes, nullptr, &filled);
      return filled;
    });
  }
  // A blocking map of the buffer's first `bytes`, and its unmap.
  void* map(const char* name, const cl::Buffer& buffer, cl_map_flags flags, std::size_t bytes);
  void unmap(const char* name, const cl::Buffer& buffer, void* pointer);
  // Runs an enqueue and records its event with the host time before it;
  // `kind`: device work, or a copy between host and device. Returns the event.
  template <class Enqueue>
  cl::Event launch(const char* name, Enqueue&& enqueue, SpanKind kind = SpanKind::device) {
    const std::int64_t before = trace_now_ns();
    const cl::Event event = enqueue();
    record(name, event, before, kind);
    return event;
  }
  // After the queue finished: each command's device time, in launch order,
  // since the last collect(): the last step's (see end_step) and any
  // recorded after it. Clears.
  std::vector<Timing> collect();
  // At the end of a step, after the queue finished: keeps the step's
  // timings for collect() (replacing the step before's, so nothing grows
  // when nobody collects) and, when tracing, records the commands as device
  // spans on the host clock (see flush_to_trace).
  void end_step(std::int64_t complete_ns);

 private:
  // One offset per step, bounded by the enqueue calls (QUEUED is stamped
  // inside them) and by the time the host saw the queue finish (see the
  // definition).
  void flush_to_trace(std::int64_t complete_ns);
  std::vector<Timing> timings_of_pending() const;
  void record(const char* name, const cl::Event& event, std::int64_t enqueue_ns, SpanKind kind);
  struct Entry {
    const char* name;
    cl::Event event;
    std::int64_t before_ns, after_ns;
    SpanKind kind;
  };
  cl::CommandQueue queue_;
  bool profiling_;
  bool sync_each_;
  std::vector<Entry> events_;
  std::vector<Timing> step_timings_;
};

// Gives PoCL a writable kernel cache: it aborts at start-up when its cache
// directory cannot be created. Sets POCL_CACHE_DIR only when it is unset and
// the default location is not writable.
void ensure_pocl_cache_dir();

}  // namespace hetsim
