#include "host/cl_runtime.h"

#include <utility>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <climits>
#include <cctype>
#include <cstdlib>
#include <filesystem>

#include "host/errors.h"

namespace hetsim {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string type_name(cl_device_type t) {
  if (t & CL_DEVICE_TYPE_GPU) return "gpu";
  if (t & CL_DEVICE_TYPE_CPU) return "cpu";
  if (t & CL_DEVICE_TYPE_ACCELERATOR) return "accelerator";
  return "other";
}

std::string svm_name(const cl::Device& d) {
  cl_device_svm_capabilities caps = 0;
  if (clGetDeviceInfo(d(), CL_DEVICE_SVM_CAPABILITIES, sizeof caps, &caps, nullptr) != CL_SUCCESS ||
      caps == 0)
    return "none";
  std::string s;
  auto add = [&](cl_device_svm_capabilities bit, const char* name) {
    if (caps & bit) s += (s.empty() ? "" : ", ") + std::string(name);
  };
  add(CL_DEVICE_SVM_COARSE_GRAIN_BUFFER, "coarse-grain buffer");
  add(CL_DEVICE_SVM_FINE_GRAIN_BUFFER, "fine-grain buffer");
  add(CL_DEVICE_SVM_FINE_GRAIN_SYSTEM, "fine-grain system");
  add(CL_DEVICE_SVM_ATOMICS, "atomics");
  return s;
}

std::string device_list_text(const std::vector<DeviceInfo>& devices) {
  std::string s;
  for (const DeviceInfo& d : devices)
    s += (s.empty() ? " " : "; ") + std::to_string(d.index) + ": " + d.name + " (" + d.type + ", " + d.platform + ")";
  return s;
}

}  // namespace

LaunchLog::LaunchLog(cl::CommandQueue queue, bool profiling)
    : queue_(std::move(queue)), profiling_(profiling) {
  const char* sync = std::getenv("HETSIM_CL_SYNC");
  sync_each_ = sync && std::string(sync) == "1";
}

cl::Event LaunchLog::write(const char* name, const cl::Buffer& buffer, bool blocking, std::size_t offset,
                           std::size_t bytes, const void* host, SpanKind kind) {
  return launch(name, [&] {
    cl::Event written;
    queue_.enqueueWriteBuffer(buffer, blocking ? CL_TRUE : CL_FALSE, offset, bytes, host, nullptr, &written);
    return written;
  }, kind);
}

cl::Event LaunchLog::read(const char* name, const cl::Buffer& buffer, bool blocking, std::size_t offset,
                          std::size_t bytes, void* host, SpanKind kind) {
  return launch(name, [&] {
    cl::Event done;
    queue_.enqueueReadBuffer(buffer, blocking ? CL_TRUE : CL_FALSE, offset, bytes, host, nullptr, &done);
    return done;
  }, kind);
}

void* LaunchLog::map(const char* name, const cl::Buffer& buffer, cl_map_flags flags, std::size_t bytes) {
  void* pointer = nullptr;
  launch(name, [&] {
    cl::Event mapped;
    pointer = queue_.enqueueMapBuffer(buffer, CL_TRUE, flags, 0, bytes, nullptr, &mapped);
    return mapped;
  });
  return pointer;
}

void LaunchLog::unmap(const char* name, const cl::Buffer& buffer, void* pointer) {
  launch(name, [&] {
    cl::Event unmapped;
    queue_.enqueueUnmapMemObject(buffer, pointer, nullptr, &unmapped);
    return unmapped;
  });
}

void LaunchLog::record(const char* name, const cl::Event& event, std::int64_t enqueue_ns, SpanKind kind) {
  if (profiling_) {
    const std::int64_t after = trace_now_ns();
    events_.push_back({name, event, enqueue_ns, after, kind});
  }
  if (sync_each_) {
    try {
      queue_.finish();
    } catch (const cl::Error& e) {
      throw DeviceError(std::string("device command '") + name + "' failed: " + e.what() + " (" +
                        std::to_string(e.err()) + ")");
    }
  }
}

std::vector<LaunchLog::Timing> LaunchLog::timings_of_pending() const {
  std::vector<Timing> timings;
  for (const Entry& e : events_) {
    const auto start = e.event.getProfilingInfo<CL_PROFILING_COMMAND_START>();
    const auto end = e.event.getProfilingInfo<CL_PROFILING_COMMAND_END>();
    timings.push_back({e.name, double(end - start) * 1e-6});
  }
  return timings;
}

std::vector<LaunchLog::Timing> LaunchLog::collect() {
  for (const Timing& t : timings_of_pending()) step_timings_.push_back(t);
  events_.clear();
  return std::exchange(step_timings_, {});
}

void LaunchLog::end_step(std::int64_t complete_ns) {
  if (events_.empty()) return;
  step_timings_ = timings_of_pending();
  if (Trace::instance().enabled()) flush_to_trace(complete_ns);
  events_.clear();
}

void LaunchLog::flush_to_trace(std::int64_t complete_ns) {
  // One offset for the step, host = device + offset. With T the true offset:
  // each command was queued before its enqueue call returned, so
  // after - QUEUED >= T; every command ended before the host saw the queue
  // finish, so complete - END >= T. The smallest of these bounds is >= T and
  // keeps every span inside [before the enqueue, completion seen], and one
  // offset keeps the queue's order.
  struct Times {
    std::int64_t queued, start, end;
  };
  std::vector<Times> times;
  std::int64_t offset = INT64_MAX;
  for (Entry& e : events_) {
    const Times t{std::int64_t(e.event.getProfilingInfo<CL_PROFILING_COMMAND_QUEUED>()),
                  std::int64_t(e.event.getProfilingInfo<CL_PROFILING_COMMAND_START>()),
                  std::int64_t(e.event.getProfilingInfo<CL_PROFILING_COMMAND_END>())};
    offset = std::min({offset, e.after_ns - t.queued, complete_ns - t.end});
    times.push_back(t);
  }
  Trace& trace = Trace::instance();
  const int track = trace.device_track();
  for (std::size_t i = 0; i < events_.size(); ++i) {
    trace.record_device(Span{events_[i].name, events_[i].kind, track, times[i].start + offset,
                             times[i].end + offset, events_[i].before_ns, complete_ns});
  }
}

std::size_t round_up(std::size_t n, std::size_t group) { return (n + group - 1) / group * group; }

std::size_t pick_group_size(const cl::Device& device, std::size_t wanted) {
  const std::size_t max = device.getInfo<CL_DEVICE_MAX_WORK_GROUP_SIZE>();
  std::size_t g = 1;
  while (g * 2 <= wanted && g * 2 <= max) g *= 2;
  return g;
}

cl::Buffer device_buffer(const cl::Context& context, std::size_t bytes) {
  return cl::Buffer(context, CL_MEM_READ_WRITE, std::max<std::size_t>(bytes, 4));
}

void ensure_pocl_cache_dir() {
  if (std::getenv("POCL_CACHE_DIR")) return;
  namespace fs = std::filesystem;
  std::error_code ec;
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  fs::path base = xdg ? fs::path(xdg) : home ? fs::path(home) / ".cache" : fs::path();
  if (!base.empty()) {
    fs::create_directories(base / "pocl", ec);
    if (!ec && access((base / "pocl").c_str(), W_OK) == 0) return;
  }
  const fs::path fallback = fs::temp_directory_path(ec) / ("hetsim-pocl-cache-" + std::to_string(getuid()));
  fs::create_directories(fallback, ec);
  setenv("POCL_CACHE_DIR", fallback.c_str(), 0);
}

std::vector<DeviceInfo> list_devices() {
  ensure_pocl_cache_dir();
  std::vector<cl::Platform> platforms;
  cl_int err = CL_SUCCESS;
  try {
    err = cl::Platform::get(&platforms);
  } catch (const cl::Error& e) {
    err = e.err();
  }
  if (err != CL_SUCCESS || platforms.empty()) {
    throw DeviceError(
        "no OpenCL platform found (error " + std::to_string(err) +
        "). Install an OpenCL driver: on Debian `apt-get install pocl-opencl-icd` for the CPU, or "
        "your GPU vendor's ICD; `clinfo` should then list a platform. Or run with --mode "
        "reference, which needs no device.");
  }
  std::vector<DeviceInfo> devices;
  for (const cl::Platform& platform : platforms) {
    std::vector<cl::Device> found;
    try {
      platform.getDevices(CL_DEVICE_TYPE_ALL, &found);
    } catch (const cl::Error&) {
      continue;  // a platform with no devices
    }
    for (const cl::Device& d : found) {
      DeviceInfo info;
      info.index = int(devices.size());
      info.platform = platform.getInfo<CL_PLATFORM_NAME>();
      info.name = d.getInfo<CL_DEVICE_NAME>();
      info.type = type_name(d.getInfo<CL_DEVICE_TYPE>());
      info.compute_units = d.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>();
      info.opencl_c_version = d.getInfo<CL_DEVICE_OPENCL_C_VERSION>();
      cl_bool unified = CL_FALSE;
      clGetDeviceInfo(d(), CL_DEVICE_HOST_UNIFIED_MEMORY, sizeof unified, &unified, nullptr);
      info.unified_memory = unified == CL_TRUE;
      info.svm = svm_name(d);
      info.global_memory = d.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
      info.max_allocation = d.getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>();
      info.correctly_rounded_sqrt =
          (d.getInfo<CL_DEVICE_SINGLE_FP_CONFIG>() & CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT) != 0;
      info.device = d;
      devices.push_back(std::move(info));
    }
  }
  if (devices.empty()) {
    throw DeviceError("OpenCL platforms were found but no devices. Check the driver with `clinfo`.");
  }
  return devices;
}

DeviceInfo select_device(const std::string& selector_in) {
  std::vector<DeviceInfo> devices = list_devices();
  std::string selector = selector_in;
  std::string named_by = "--device";  // what the messages say gave the selector
  if (selector.empty()) {
    if (const char* env = std::getenv("HETSIM_DEVICE")) {
      selector = env;
      named_by = "HETSIM_DEVICE";
    }
  }
  if (selector.empty()) {
    for (const char* type : {"gpu", "cpu"})
      for (const DeviceInfo& d : devices)
        if (d.type == type) return d;
    return devices.front();
  }
  const bool numeric = std::all_of(selector.begin(), selector.end(), [](unsigned char c) { return std::isdigit(c); });
  if (numeric) {
    // Compared as text first: stoul throws on an index past 64 bits.
    const std::string digits = selector.substr(std::min(selector.find_first_not_of('0'), selector.size() - 1));
    if (digits.size() < 10 && std::stoul(digits) < devices.size()) return devices[std::stoul(digits)];
    throw DeviceError(named_by + ": device index " + cut_for_message(selector) + " does not exist; devices:" +
                      device_list_text(devices));
  }
  const std::string wanted = lower(selector);
  for (const DeviceInfo& d : devices)
    if (d.type == wanted) return d;
  for (const DeviceInfo& d : devices)
    if (lower(d.name).find(wanted) != std::string::npos || lower(d.platform).find(wanted) != std::string::npos)
      return d;
  throw DeviceError(named_by + ": no OpenCL device matches '" + cut_for_message(selector) +
                    "' (give an index, a type gpu/cpu/accelerator, or part of a name); devices:" +
                    device_list_text(devices));
}

cl::Program build_program(const cl::Context& context, const DeviceInfo& device,
                          const std::string& kernel_file) {
  return build_program_source(context, device, kernel_file, embedded_kernel_source(kernel_file));
}

cl::Program build_program_source(const cl::Context& context, const DeviceInfo& device,
                                 const std::string& kernel_file, const std::string& source) {
  cl::Program program(context, source);
  // Correctly rounded sqrt and division, and no contraction (the kernels say
  // FP_CONTRACT OFF), so the kernels round like the host reference.
  std::string options = "-cl-std=CL1.2";
  if (device.correctly_rounded_sqrt) options += " -cl-fp32-correctly-rounded-divide-sqrt";
  try {
    program.build({device.device}, options.c_str());
  } catch (const cl::BuildError& e) {
    std::string log;
    for (const auto& [dev, text] : e.getBuildLog()) log += text;
    throw DeviceError("OpenCL kernel build failed: cl/" + kernel_file + " on device '" + device.name +
                      "' (" + device.platform + "), options '" + options + "'. Build log:\n" + log);
  } catch (const cl::Error& e) {
    std::string log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device.device);
    throw DeviceError("OpenCL kernel build failed: cl/" + kernel_file + " on device '" + device.name +
                      "' (" + std::string(e.what()) + " " + std::to_string(e.err()) + "). Build log:\n" + log);
  }
  return program;
}

}  // namespace hetsim
