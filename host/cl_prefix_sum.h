// A prefix sum on the OpenCL device, over the scan kernels of
// cl/small_pipeline.cl: the grid build's cell starts, and the gpu mode's
// reaction offsets.
#pragma once

#include <CL/opencl.hpp>
#include <cstddef>
#include <vector>

#include "host/cl_runtime.h"

namespace hetsim {

// Exclusive prefix sum of unsigned ints on the device: out[i] = sum of
// in[0..i). Multi-level: each level scans chunks of kChunk elements, one
// work-item a chunk, and the chunk totals are scanned by the next level.
class ClPrefixSum {
 public:
  ClPrefixSum(const cl::Context& context, const cl::Program& program, const cl::Device& device,
              std::size_t max_count);
  // Scans in[first .. first + count) into out[first ..], each launch on
  // `queue` through `log` (a log of the same queue).
  void run(cl::CommandQueue& queue, const cl::Buffer& in, const cl::Buffer& out, std::size_t count, LaunchLog& log,
           std::size_t first = 0);
  static constexpr std::size_t kChunk = 32;

 private:
  void run_level(cl::CommandQueue& queue, const cl::Buffer& in, const cl::Buffer& out,
                 std::size_t count, std::size_t level, LaunchLog& log, std::size_t first);
  std::size_t group_;
  std::vector<cl::Buffer> sums_, scanned_sums_;  // one pair per level
  cl::Buffer zero_;                              // the offset of the only chunk of the top level
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl_uint, cl_uint, cl_uint> chunk_sums_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl_uint, cl_uint, cl_uint> chunk_write_;
};

}  // namespace hetsim
