#pragma once
#include <algorithm>
#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>  // SSE2: part of every x86-64 CPU, so no -m flag is needed
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>  // AVX2 (D4): used only under the "avx2" target, chosen at run time
#endif

namespace grainfork::lanes {

#if defined(__SSE2__)
/// Two doubles evaluated side by side (SSE2). Every operation is the IEEE-754 operation of each
/// lane, so a formula written once for `double` and for `D2` gives the same bits per lane; the
/// point is throughput: one packed division or square root costs about what a scalar one does,
/// and the contact law spends most of its time in three of each.
struct D2 {
    __m128d v;
    D2() = default;
    explicit D2(__m128d x) : v(x) {}
    D2(double x) : v(_mm_set1_pd(x)) {}  // NOLINT: broadcasts, like a scalar in a formula
    static D2 of(double lane0, double lane1) { return D2(_mm_set_pd(lane1, lane0)); }
    double lane0() const { return _mm_cvtsd_f64(v); }
    double lane1() const { return _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)); }
};
/// Per-lane truth value (all bits set or clear), the result of comparing two D2.
struct M2 {
    __m128d m;
};

inline D2 operator+(D2 a, D2 b) {
    return D2(_mm_add_pd(a.v, b.v));
}
inline D2 operator-(D2 a, D2 b) {
    return D2(_mm_sub_pd(a.v, b.v));
}
inline D2 operator*(D2 a, D2 b) {
    return D2(_mm_mul_pd(a.v, b.v));
}
inline D2 operator/(D2 a, D2 b) {
    return D2(_mm_div_pd(a.v, b.v));
}
// sign flip, as -x
inline D2 operator-(D2 a) {
    return D2(_mm_xor_pd(a.v, _mm_set1_pd(-0.0)));
}
inline D2 sqrt(D2 a) {
    return D2(_mm_sqrt_pd(a.v));
}
// clears the sign bit, as std::abs
inline D2 abs(D2 a) {
    return D2(_mm_andnot_pd(_mm_set1_pd(-0.0), a.v));
}
// false on NaN, as >
inline M2 operator>(D2 a, D2 b) {
    return M2{_mm_cmpgt_pd(a.v, b.v)};
}
// true on NaN, as !=
inline M2 operator!=(D2 a, D2 b) {
    return M2{_mm_cmpneq_pd(a.v, b.v)};
}
// false on NaN, as < and <=
inline M2 operator<(D2 a, D2 b) {
    return M2{_mm_cmplt_pd(a.v, b.v)};
}
inline M2 operator<=(D2 a, D2 b) {
    return M2{_mm_cmple_pd(a.v, b.v)};
}
// as std::min(a, b), (b < a) ? b : a, NaN included (minpd returns its second operand unless
// the first is less)
inline D2 min(D2 a, D2 b) {
    return D2(_mm_min_pd(b.v, a.v));
}
inline M2 operator&(M2 a, M2 b) {
    return {_mm_and_pd(a.m, b.m)};
}
inline bool any(M2 a) {
    return _mm_movemask_pd(a.m) != 0;
}
inline bool lane0(M2 a) {
    return (_mm_movemask_pd(a.m) & 1) != 0;
}
inline bool lane1(M2 a) {
    return (_mm_movemask_pd(a.m) & 2) != 0;
}
/// a where m, else b.
inline D2 select(M2 m, D2 a, D2 b) {
    return D2(_mm_or_pd(_mm_and_pd(m.m, a.v), _mm_andnot_pd(m.m, b.v)));
}

#else  // no SSE2 (not x86-64): the same interface on two plain doubles, the same bits
/// Two doubles evaluated side by side; see the SSE2 version above.
struct D2 {
    double a, b;
    D2() = default;
    D2(double x) : a(x), b(x) {}  // NOLINT: broadcasts, like a scalar in a formula
    D2(double x, double y) : a(x), b(y) {}
    static D2 of(double lane0, double lane1) { return D2(lane0, lane1); }
    double lane0() const { return a; }
    double lane1() const { return b; }
};
struct M2 {
    bool a, b;
};
inline D2 operator+(D2 x, D2 y) {
    return D2(x.a + y.a, x.b + y.b);
}
inline D2 operator-(D2 x, D2 y) {
    return D2(x.a - y.a, x.b - y.b);
}
inline D2 operator*(D2 x, D2 y) {
    return D2(x.a * y.a, x.b * y.b);
}
inline D2 operator/(D2 x, D2 y) {
    return D2(x.a / y.a, x.b / y.b);
}
inline D2 operator-(D2 x) {
    return D2(-x.a, -x.b);
}
inline D2 sqrt(D2 x) {
    return D2(std::sqrt(x.a), std::sqrt(x.b));
}
inline D2 abs(D2 x) {
    return D2(std::abs(x.a), std::abs(x.b));
}
inline M2 operator>(D2 x, D2 y) {
    return M2{x.a > y.a, x.b > y.b};
}
inline M2 operator!=(D2 x, D2 y) {
    return M2{x.a != y.a, x.b != y.b};
}
inline M2 operator<(D2 x, D2 y) {
    return M2{x.a < y.a, x.b < y.b};
}
inline M2 operator<=(D2 x, D2 y) {
    return M2{x.a <= y.a, x.b <= y.b};
}
inline D2 min(D2 x, D2 y) {
    return D2(std::min(x.a, y.a), std::min(x.b, y.b));
}
inline M2 operator&(M2 x, M2 y) {
    return M2{x.a && y.a, x.b && y.b};
}
inline bool any(M2 x) {
    return x.a || x.b;
}
inline bool lane0(M2 x) {
    return x.a;
}
inline bool lane1(M2 x) {
    return x.b;
}
inline D2 select(M2 m, D2 x, D2 y) {
    return D2(m.a ? x.a : y.a, m.b ? x.b : y.b);
}
#endif

#if defined(__x86_64__) && defined(__GNUC__)
#define GRAINFORK_HAVE_D4 1
// Four doubles side by side (AVX2), for the code paths compiled for AVX2 and chosen at run time
// where the CPU has it (engine/PairForces.cpp: avx2_available()). The same IEEE-754 operations
// per lane as D2 and as double — vaddpd, vsubpd, vmulpd, vdivpd, vsqrtpd are correctly rounded,
// and no fused multiply-add is enabled ("avx2" does not imply "fma", and -ffp-contract=off) —
// so the lanes give the bits of D2 and of the scalar formula. Everything here carries the
// "avx2" target (GRAINFORK_AVX2): only functions compiled for AVX2 may call it.
#define GRAINFORK_AVX2 __attribute__((target("avx2")))
struct D4 {
    __m256d v;
    D4() = default;
    GRAINFORK_AVX2 explicit D4(__m256d x) : v(x) {}
    GRAINFORK_AVX2 D4(double x)
        : v(_mm256_set1_pd(x)) {}  // NOLINT: broadcasts, like a scalar in a formula
    GRAINFORK_AVX2 static D4 load(const double* a) { return D4(_mm256_loadu_pd(a)); }
    GRAINFORK_AVX2 void store(double* a) const { _mm256_storeu_pd(a, v); }
};
struct M4 {
    __m256d m;
};
GRAINFORK_AVX2 inline D4 operator+(D4 a, D4 b) {
    return D4(_mm256_add_pd(a.v, b.v));
}
GRAINFORK_AVX2 inline D4 operator-(D4 a, D4 b) {
    return D4(_mm256_sub_pd(a.v, b.v));
}
GRAINFORK_AVX2 inline D4 operator*(D4 a, D4 b) {
    return D4(_mm256_mul_pd(a.v, b.v));
}
GRAINFORK_AVX2 inline D4 operator/(D4 a, D4 b) {
    return D4(_mm256_div_pd(a.v, b.v));
}
GRAINFORK_AVX2 inline D4 operator-(D4 a) {
    return D4(_mm256_xor_pd(a.v, _mm256_set1_pd(-0.0)));
}
GRAINFORK_AVX2 inline D4 sqrt(D4 a) {
    return D4(_mm256_sqrt_pd(a.v));
}
GRAINFORK_AVX2 inline D4 abs(D4 a) {
    return D4(_mm256_andnot_pd(_mm256_set1_pd(-0.0), a.v));
}
// ordered, quiet: false on NaN, as > (and as _mm_cmpgt_pd)
GRAINFORK_AVX2 inline M4 operator>(D4 a, D4 b) {
    return M4{_mm256_cmp_pd(a.v, b.v, _CMP_GT_OQ)};
}
// unordered, quiet: true on NaN, as != (and as _mm_cmpneq_pd)
GRAINFORK_AVX2 inline M4 operator!=(D4 a, D4 b) {
    return M4{_mm256_cmp_pd(a.v, b.v, _CMP_NEQ_UQ)};
}
// ordered, quiet: false on NaN, as < and <=
GRAINFORK_AVX2 inline M4 operator<(D4 a, D4 b) {
    return M4{_mm256_cmp_pd(a.v, b.v, _CMP_LT_OQ)};
}
GRAINFORK_AVX2 inline M4 operator<=(D4 a, D4 b) {
    return M4{_mm256_cmp_pd(a.v, b.v, _CMP_LE_OQ)};
}
// as std::min(a, b) (see D2's)
GRAINFORK_AVX2 inline D4 min(D4 a, D4 b) {
    return D4(_mm256_min_pd(b.v, a.v));
}
GRAINFORK_AVX2 inline M4 operator&(M4 a, M4 b) {
    return {_mm256_and_pd(a.m, b.m)};
}
GRAINFORK_AVX2 inline bool any(M4 a) {
    return _mm256_movemask_pd(a.m) != 0;
}
/// Bit k set: lane k is true.
GRAINFORK_AVX2 inline unsigned bits(M4 a) {
    return static_cast<unsigned>(_mm256_movemask_pd(a.m));
}
GRAINFORK_AVX2 inline D4 select(M4 m, D4 a, D4 b) {
    return D4(_mm256_blendv_pd(b.v, a.v, m.m));
}
#endif

// The same vocabulary for plain doubles, so one formula serves both.
using std::abs;
using std::sqrt;
inline double min(double a, double b) {
    return std::min(a, b);
}
inline bool any(bool a) {
    return a;
}
inline double select(bool m, double a, double b) {
    return m ? a : b;
}

template <class V>
struct MaskOf;
template <>
struct MaskOf<double> {
    using type = bool;
};
template <>
struct MaskOf<D2> {
    using type = M2;
};
#if defined(GRAINFORK_HAVE_D4)
template <>
struct MaskOf<D4> {
    using type = M4;
};
#endif
template <class V>
using Mask = typename MaskOf<V>::type;

}  // namespace grainfork::lanes
