/*
 * kernels.c - the matrix loops of the core (kernels_body.h), built twice: as portable C,
 * and, with GCC or Clang on x86-64, for AVX2 as well, which an instance uses when its CPU
 * and operating system have it (ctl_kernels_avx2, asked once by ctl_create). The copies
 * give the same results bit for bit; with the AVX2 copy a step of the paper's 64 rules
 * takes about 40 % fewer instructions (docs/speed.md). Define CTL_PORTABLE_KERNELS to build
 * the portable copy alone.
 *
 * Not on Windows with GCC, whose MinGW builds do not align the stack for AVX spills.
 */
#include <math.h>

#include "ctl_internal.h"

#if !defined(CTL_PORTABLE_KERNELS) && defined(__GNUC__) && defined(__x86_64__) \
    && !(defined(_WIN32) && !defined(__clang__))
#define CTL_AVX2_KERNELS 1
#include <cpuid.h>
#else
#define CTL_AVX2_KERNELS 0
#endif

#define KERNEL(name) name##_portable
#define KERNEL_TARGET
#define KERNEL_VECTORS 0
#include "kernels_body.h"
#undef KERNEL
#undef KERNEL_TARGET
#undef KERNEL_VECTORS

#if CTL_AVX2_KERNELS
/* Four doubles, GCC's and Clang's vector extension; may_alias: it reads and writes arrays
 * of double; aligned(8): no alignment assumed beyond a double's. */
typedef double CtlVector __attribute__((vector_size(32), may_alias, aligned(8)));
#define KERNEL(name) name##_avx2
#define KERNEL_TARGET __attribute__((target("avx2")))
#define KERNEL_VECTORS 1
#include "kernels_body.h"
#undef KERNEL
#undef KERNEL_TARGET
#undef KERNEL_VECTORS

/* CPUID leaf 1: ECX bit 27 OSXSAVE, bit 28 AVX; leaf 7: EBX bit 5 AVX2. */
static const unsigned CPUID_OSXSAVE = 1u << 27, CPUID_AVX = 1u << 28, CPUID_AVX2 = 1u << 5;
/* XCR0 bits 1 and 2: the operating system saves the SSE and the AVX (YMM) registers. */
static const unsigned XCR0_SSE_AVX = 6u;

int ctl_kernels_avx2(void)
{
    unsigned a, b, c, d;
    if (__get_cpuid_max(0, NULL) < 7u)
        return 0;
    __cpuid(1, a, b, c, d);
    if ((c & CPUID_OSXSAVE) == 0 || (c & CPUID_AVX) == 0)
        return 0;
    __asm__("xgetbv" : "=a"(a), "=d"(d) : "c"(0u)); /* XCR0 */
    if ((a & XCR0_SSE_AVX) != XCR0_SSE_AVX)
        return 0;
    __cpuid_count(7, 0, a, b, c, d);
    return (b & CPUID_AVX2) != 0;
}
#else
int ctl_kernels_avx2(void) { return 0; }
#endif

/* The dispatch: the AVX2 copy when avx2 is set (only ever where ctl_kernels_avx2 said so). */
#if CTL_AVX2_KERNELS
#define DISPATCH(avx2, name, args)     \
    do {                               \
        if (avx2)                      \
            name##_avx2 args;          \
        else                           \
            name##_portable args;      \
    } while (0)
#else
#define DISPATCH(avx2, name, args) ((void)(avx2), name##_portable args)
#endif

void ctl_symmetric_times(int avx2, const double *b, size_t ld, size_t m, const double *x,
                         double *y)
{
    DISPATCH(avx2, symmetric_times, (b, ld, m, x, y));
}

void ctl_rank_one_times(int avx2, double *b, size_t ld, size_t m, const double *z,
                        const double *x, double *y)
{
    DISPATCH(avx2, rank_one_times, (b, ld, m, z, x, y));
}

void ctl_tridiagonalise(int avx2, double *a, size_t n, size_t ld, double *d, double *e,
                        double *p)
{
    DISPATCH(avx2, tridiagonalise, (a, n, ld, d, e, p));
}

void ctl_combine3(int avx2, double *y, double a, const double *x, double b, const double *u,
                  double c, const double *v, size_t n)
{
    DISPATCH(avx2, combine3, (y, a, x, b, u, c, v, n));
}

void ctl_combine2(int avx2, double *y, double a, const double *x, double b, const double *u,
                  size_t n)
{
    DISPATCH(avx2, combine2, (y, a, x, b, u, n));
}

void ctl_add_increment(int avx2, double *W, double *increment, double *row, double a,
                       const double *other, double b, size_t n)
{
    DISPATCH(avx2, add_increment, (W, increment, row, a, other, b, n));
}

double ctl_dot_kernel(int avx2, const double *x, const double *y, size_t n)
{
#if CTL_AVX2_KERNELS
    return avx2 ? dot_avx2(x, y, n) : dot_portable(x, y, n);
#else
    return (void)avx2, dot_portable(x, y, n);
#endif
}
