#include "host/cl_prefix_sum.h"

namespace hetsim {
namespace {

constexpr cl_uint kZero = 0;

}  // namespace

ClPrefixSum::ClPrefixSum(const cl::Context& context, const cl::Program& program,
                         const cl::Device& device, std::size_t max_count)
    : group_(pick_group_size(device, 64)),
      zero_(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, sizeof(cl_uint), const_cast<cl_uint*>(&kZero)),
      chunk_sums_(program, "scan_chunk_sums"),
      chunk_write_(program, "scan_chunk_write") {
  for (std::size_t n = max_count; n > kChunk;) {
    const std::size_t chunks = (n + kChunk - 1) / kChunk;
    sums_.push_back(device_buffer(context, chunks * sizeof(cl_uint)));
    scanned_sums_.push_back(device_buffer(context, chunks * sizeof(cl_uint)));
    n = chunks;
  }
}

void ClPrefixSum::run(cl::CommandQueue& queue, const cl::Buffer& in, const cl::Buffer& out,
                      std::size_t count, LaunchLog& log, std::size_t first) {
  if (count == 0) return;
  run_level(queue, in, out, count, 0, log, first);
}

void ClPrefixSum::run_level(cl::CommandQueue& queue, const cl::Buffer& in, const cl::Buffer& out,
                            std::size_t count, std::size_t level, LaunchLog& log, std::size_t first) {
  const std::size_t chunks = (count + kChunk - 1) / kChunk;
  const cl::EnqueueArgs args(queue, cl::NDRange(round_up(chunks, group_)), cl::NDRange(group_));
  const cl::Buffer* offsets = &zero_;
  if (chunks > 1) {
    log.launch("scan_chunk_sums",
               [&] { return chunk_sums_(args, in, sums_.at(level), cl_uint(first), cl_uint(count), cl_uint(kChunk)); });
    run_level(queue, sums_[level], scanned_sums_[level], chunks, level + 1, log, 0);
    offsets = &scanned_sums_[level];
  }
  log.launch("scan_chunk_write",
             [&] { return chunk_write_(args, in, out, *offsets, cl_uint(first), cl_uint(count), cl_uint(kChunk)); });
}

}  // namespace hetsim
