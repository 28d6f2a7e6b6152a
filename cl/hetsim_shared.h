/* Hetsim's shared headers (this umbrella includes all but the fluid's
 * solver-specific two, fluid_sph.h and fluid_bodies.h): compiled both as C++ (the host
 * reference, the CPU paths) and as OpenCL C (the files in cl/, where they are
 * inlined at build time), so the structs and the contact math exist once and
 * every kernel calls the very same functions as its host reference. Each
 * topic is its own header; a kernel file includes only those it needs.
 *
 *   platform.h   OpenCL C vs C++: qualifiers, hs_float2, math, atomics
 *   types.h      the structs shared by host and kernels, sizes checked
 *   contact.h    the contact model: disk-disk and disk-wall forces
 *   bodies.h     rigid-body shapes: contacts and fixed-point reaction sums
 *   grid.h       the uniform grid's cells
 *   gather.h     the small particles' per-particle gather
 *   integrate.h  symplectic Euler and the step's failure report
 *   fluid.h      the fluid material: position-based fluids' passes
 *   (fluid_sph.h  the force-based sph solver's passes;
 *    fluid_bodies.h  the fluid's coupling with the rigid bodies) */
#ifndef HETSIM_SHARED_H
#define HETSIM_SHARED_H

#include "cl/platform.h"
#include "cl/types.h"
#include "cl/contact.h"
#include "cl/bodies.h"
#include "cl/grid.h"
#include "cl/gather.h"
#include "cl/integrate.h"
#include "cl/fluid.h"

#endif /* HETSIM_SHARED_H */
