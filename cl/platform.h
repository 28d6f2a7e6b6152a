/* What lets one header compile both as C++ (the host reference, the CPU
 * paths) and as OpenCL C (the files in cl/, where it is inlined at build
 * time): the function and address-space qualifiers, hs_float2 and its
 * operators, the math calls, the 64-bit integers and a 32-bit atomic add.
 *
 * Rounding: both sides compile with floating-point contraction off and
 * correctly rounded division and square root, so the same inputs give the
 * same bits on the host and on a conforming device. */
#ifndef HS_CL_PLATFORM_H
#define HS_CL_PLATFORM_H

#ifdef __OPENCL_VERSION__
#pragma OPENCL FP_CONTRACT OFF
#define HS_FN inline
#define HS_GLOBAL __global
typedef float2 hs_float2;
#define hs_make_float2(x, y) ((float2)((x), (y)))
#define hs_sqrt(x) sqrt(x)
#define hs_floor(x) floor(x)
#define hs_isfinite(x) isfinite(x)
#else
#include <atomic>
#include <cmath>
#define HS_FN inline
#define HS_GLOBAL
struct hs_float2 {
  float x, y;
};
inline hs_float2 hs_make_float2(float x, float y) { return hs_float2{x, y}; }
inline hs_float2 operator+(hs_float2 a, hs_float2 b) { return {a.x + b.x, a.y + b.y}; }
inline hs_float2 operator-(hs_float2 a, hs_float2 b) { return {a.x - b.x, a.y - b.y}; }
inline hs_float2 operator-(hs_float2 a) { return {-a.x, -a.y}; }
inline hs_float2 operator*(hs_float2 a, float s) { return {a.x * s, a.y * s}; }
inline hs_float2& operator+=(hs_float2& a, hs_float2 b) { return a = a + b; }
inline hs_float2& operator-=(hs_float2& a, hs_float2 b) { return a = a - b; }
inline float hs_sqrt(float x) { return std::sqrt(x); }
inline float hs_floor(float x) { return std::floor(x); }
inline bool hs_isfinite(float x) { return std::isfinite(x); }
#endif

#ifdef __OPENCL_VERSION__
typedef long hs_long;
typedef ulong hs_ulong;
#define HS_ATOMIC_ADD_U32(p, v) atomic_add((p), (v))
#else
typedef long long hs_long;
typedef unsigned long long hs_ulong;
#define HS_ATOMIC_ADD_U32(p, v) std::atomic_ref<unsigned int>(*(p)).fetch_add((v), std::memory_order_relaxed)
#endif

#endif /* HS_CL_PLATFORM_H */
