/* Shared assertion helpers for the cmocka unit tests (not a test program itself: the glob in
   tests/CMakeLists.txt only picks up test_*.c). cmocka 1.1.5 has no double-precision comparison
   (assert_float_equal casts to float), so these compare in double and print both numbers on failure.
   A NaN fails every check because the comparison is written as !(diff <= tol). */
#pragma once
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

/* |a - b| <= tol (absolute). */
#define CHECK_ABS(a, b, tol)                                                                                                                                                                                                                             \
  do {                                                                                                                                                                                                                                                   \
    const double a_ = (a), b_ = (b), t_ = (tol);                                                                                                                                                                                                         \
    if (!(fabs(a_ - b_) <= t_)) fail_msg("%s = %.17g vs %s = %.17g: |diff| = %.3e > tol %.3e", #a, a_, #b, b_, fabs(a_ - b_), t_);                                                                                                                       \
  } while (0)

/* |a - b| <= rtol |b| (relative to the reference b, which must be non-zero). */
#define CHECK_REL(a, b, rtol)                                                                                                                                                                                                                            \
  do {                                                                                                                                                                                                                                                   \
    const double a_ = (a), b_ = (b), t_ = (rtol)*fabs(b_);                                                                                                                                                                                               \
    if (!(fabs(a_ - b_) <= t_)) fail_msg("%s = %.17g vs %s = %.17g: rel diff = %.3e > rtol %.3e", #a, a_, #b, b_, fabs(a_ - b_) / fabs(b_), (double)(rtol));                                                                                             \
  } while (0)
