// OpenCL helpers of the kernel-vs-host tests: kernel arguments, input
// buffers from host vectors, reading results back, comparing bits.
#pragma once

#include <CL/opencl.hpp>
#include <cstring>
#include <vector>

namespace hetsim::test {

template <class... Args>
void set_args(cl::Kernel& kernel, const Args&... args) {
  cl_uint index = 0;
  (kernel.setArg(index++, args), ...);
}

template <class T>
cl::Buffer input_buffer(const cl::Context& context, const std::vector<T>& data) {
  std::vector<T> padded = data;  // OpenCL refuses empty buffers
  if (padded.empty()) padded.resize(1);
  return cl::Buffer(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, padded.size() * sizeof(T), padded.data());
}

template <class T>
std::vector<T> read_back(const cl::CommandQueue& queue, const cl::Buffer& buffer, std::size_t count) {
  std::vector<T> out(count);
  cl::copy(queue, buffer, out.begin(), out.end());
  return out;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

}  // namespace hetsim::test
